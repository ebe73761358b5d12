"""Relative links in the Markdown pages (README, docs/, generated study reports) point at files that exist
and, with ``#anchor``, at a heading of that page (GitHub's anchor rule), so a renamed heading or a moved
page cannot leave a dead link behind."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.conftest import PROJECT_ROOT

LINK = re.compile(r"(?<!!)\[[^\]\n]*\]\(([^)\s]+)\)")
"""``[text](target)``, not images (``![...](...)``, checked as files below too)."""
IMAGE = re.compile(r"!\[[^\]\n]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^(```|~~~).*?^\1", re.M | re.S)


def pages() -> list[Path]:
    return sorted([PROJECT_ROOT / "README.md", *(PROJECT_ROOT / "docs").rglob("*.md")])


def anchors(page: Path) -> set[str]:
    """The anchors GitHub gives the headings of ``page``: lower case, punctuation but ``-`` and ``_``
    dropped, spaces to ``-``; a repeated one gets ``-1``, ``-2``, ..."""
    seen: dict[str, int] = {}
    out = set()
    for line in FENCE.sub("", page.read_text()).splitlines():
        match = re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not match:
            continue
        text = re.sub(r"`|\*\*|\[([^\]]*)\]\([^)]*\)", r"\1", match.group(1))
        slug = re.sub(r"[^\w\- ]", "", text.lower()).replace(" ", "-")
        count = seen.get(slug, 0)
        seen[slug] = count + 1
        out.add(slug if count == 0 else f"{slug}-{count}")
    return out


def test_the_anchor_rule():
    page = PROJECT_ROOT / "docs" / "sweeps.md"
    assert "findings-the-papers-claims" in anchors(page)  # "### Findings: the paper's claims"
    assert "hydra-multirun-python--m-ippalsweep" in anchors(page)  # "## Hydra multirun: `python -m ippal.sweep`"


@pytest.mark.parametrize("page", pages(), ids=lambda p: str(p.relative_to(PROJECT_ROOT)))
def test_relative_links_resolve(page):
    text = FENCE.sub("", page.read_text())
    dead = []
    for target in [*LINK.findall(text), *IMAGE.findall(text)]:
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        path, _, anchor = target.partition("#")
        linked = (page.parent / path).resolve() if path else page
        if not linked.exists():
            dead.append(f"{target} (no file {linked})")
        elif anchor and linked.suffix == ".md" and anchor not in anchors(linked):
            dead.append(f"{target} (no heading with anchor #{anchor} in {linked.name})")
    assert not dead, f"{page.relative_to(PROJECT_ROOT)}: dead links: " + "; ".join(dead)
