"""Study tables embedded in hand-written pages, rebuilt from the committed records with the reports.

A page under ``docs/`` (e.g. ``docs/planning.md``) marks where a study's table goes:

    <!-- begin generated: study_planners table -->
    (anything: replaced)
    <!-- end generated -->

``python -m ippal.report.study --all docs/studies`` rebuilds every study's ``report.json`` from its
``jobs/*.json`` and then replaces each marked block of the Markdown pages beside ``docs/studies`` with
that study's main table (:func:`ippal.report.study_text.table_lines`: the same rows as its ``report.md``), a
line saying where it comes from, and its curves. So a number a page quotes from a study is never
typed by hand and never goes stale. A study without a report yet gets a line saying so.
"""

from __future__ import annotations

import logging
import os
import re
from pathlib import Path
from typing import Any

from ippal.core.atomic import atomic_write_text
from ippal.core.errors import DataError
from ippal.core.jsonio import read_json
from ippal.report.study_text import table_lines

logger = logging.getLogger(__name__)

BEGIN = re.compile(r"^<!-- begin generated: (?P<study>\S+) (?P<part>\S+) -->$")
END = "<!-- end generated -->"
PARTS = ("table",)
"""What a block can hold: ``table`` (a study's main table, with its curves)."""

REBUILD = "python -m ippal.report.study --all docs/studies"


def block_lines(studies_root: Path, study: str, part: str, page: Path) -> list[str]:
    """The Markdown lines of one generated block of ``page`` (links relative to the page)."""
    folder = studies_root / study
    link = Path(os.path.relpath(folder, page.parent)).as_posix()
    report = folder / "report.json"
    if not report.is_file():
        return [
            f"No committed records of `{study}` yet (`{link}/jobs/*.json`); this block fills in when they are "
            f"collected and `{REBUILD}` runs."
        ]
    summary: dict[str, Any] = read_json(report)
    varying = "; ".join(f"{k}: {', '.join(map(str, v))}" for k, v in summary["varying"].items())
    source = (
        f"From the {summary['jobs']} committed job records of [{study}]({link}/report.md) (seeds "
        f"{', '.join(map(str, summary['seeds']))}; {varying}), rebuilt with the study reports by `{REBUILD}`; "
        "generated, do not edit by hand."
    )
    return [source, "", *table_lines(summary), "", f"![{study}]({link}/report.png)"]


def render_page(text: str, page: Path, studies_root: Path) -> str:
    """``text`` (the page ``page``) with its generated blocks rebuilt. Raises :class:`DataError` (naming
    the page and the line) for a block without its end, a nested begin, or an unknown part."""
    out: list[str] = []
    open_at: int | None = None
    for number, line in enumerate(text.splitlines(), start=1):
        match = BEGIN.match(line.strip())
        if match:
            if open_at is not None:
                problem = f"line {number}: a new '{line.strip()}' inside the block opened at line {open_at}"
                raise DataError(page, problem)
            if match["part"] not in PARTS:
                raise DataError(page, f"line {number}: generated part {match['part']!r}: expected one of {PARTS}")
            open_at = number
            out += [line, *block_lines(studies_root, match["study"], match["part"], page)]
        elif line.strip() == END:
            if open_at is None:
                raise DataError(page, f"line {number}: '{END}' without a '<!-- begin generated: ... -->' before it")
            open_at = None
            out.append(line)
        elif open_at is None:
            out.append(line)
    if open_at is not None:
        raise DataError(page, f"line {open_at}: the generated block opened here has no '{END}' after it")
    return "\n".join(out) + ("\n" if text.endswith("\n") else "")


def refresh_page(page: Path, studies_root: Path) -> bool:
    """Rewrite ``page`` with its generated blocks rebuilt (atomically, only if they changed); whether it
    changed."""
    text = page.read_text(encoding="utf-8")
    new = render_page(text, page, studies_root)
    if new == text:
        return False
    atomic_write_text(page, new)
    logger.info("generated blocks: %s", page)
    return True


def refresh_pages(studies_root: Path) -> list[Path]:
    """Refresh the generated blocks of every Markdown page beside ``studies_root`` (``docs/*.md`` for
    ``docs/studies``); the pages that changed."""
    studies_root = Path(studies_root)
    pages = sorted(studies_root.parent.glob("*.md"))
    return [page for page in pages if refresh_page(page, studies_root)]
