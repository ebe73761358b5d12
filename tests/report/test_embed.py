"""Study tables embedded in hand-written pages: filled from the records, idempotent, bad markers named."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from ippal.core.errors import DataError
from ippal.report import embed, study
from tests.conftest import PROJECT_ROOT

FIXTURE = PROJECT_ROOT / "tests" / "fixtures" / "study_small"

PAGE = """# Planning

Text before.

<!-- begin generated: study_small table -->
a stale number 0.999 typed by hand
<!-- end generated -->

Text after.
"""


@pytest.fixture
def docs(tmp_path: Path) -> Path:
    shutil.copytree(FIXTURE, tmp_path / "studies" / "study_small")
    (tmp_path / "page.md").write_text(PAGE)
    return tmp_path


def test_the_block_is_the_study_reports_table_and_the_rest_of_the_page_stays(docs):
    study.main(["--all", str(docs / "studies")])  # the one rebuild command fills the page's block too
    text = (docs / "page.md").read_text()
    assert "0.999" not in text
    assert text.startswith("# Planning\n\nText before.\n\n<!-- begin generated: study_small table -->\n")
    assert text.endswith("<!-- end generated -->\n\nText after.\n")
    report = (docs / "studies" / "study_small" / "report.md").read_text()
    table = report.split("\n\n| group |")[1].split("\n\n")[0]  # the main table (the signal table follows)
    table = ["| group |" + table.splitlines()[0]] + [x for x in table.splitlines()[1:] if x.startswith("| ")]
    assert len(table) == 4  # the header and the three groups
    block = text.split("<!-- begin generated: study_small table -->\n")[1].split("<!-- end generated -->")[0]
    assert [line for line in block.splitlines() if line.startswith("| ")] == table
    assert "[study_small](studies/study_small/report.md)" in block  # links relative to the page
    assert "![study_small](studies/study_small/report.png)" in block
    assert "From the 9 committed job records" in block
    assert embed.refresh_pages(docs / "studies") == []  # a second rebuild changes nothing


def test_a_study_without_a_report_says_so(tmp_path):
    (tmp_path / "studies").mkdir()
    page = tmp_path / "page.md"
    page.write_text(PAGE)
    assert embed.refresh_page(page, tmp_path / "studies")
    assert "No committed records of `study_small` yet" in page.read_text()


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("<!-- begin generated: study_small table -->\nno end\n", "line 1: the generated block opened here has no"),
        ("x\n<!-- end generated -->\n", "line 2: '<!-- end generated -->' without"),
        (
            "<!-- begin generated: a table -->\n<!-- begin generated: b table -->\n<!-- end generated -->\n",
            "line 2: a new",
        ),
        ("<!-- begin generated: study_small curves -->\n<!-- end generated -->\n", "generated part 'curves'"),
    ],
)
def test_bad_markers_name_the_page_and_the_line_and_write_nothing(tmp_path, text, problem):
    (tmp_path / "studies").mkdir()
    page = tmp_path / "page.md"
    page.write_text(text)
    with pytest.raises(DataError, match=problem) as info:
        embed.refresh_page(page, tmp_path / "studies")
    assert str(page) in str(info.value)
    assert page.read_text() == text


def test_the_committed_pages_are_what_the_committed_reports_give():
    """docs/planning.md's study table is generated: rebuild it (`python -m ippal.report.study --all
    docs/studies`) when the records change."""
    docs = PROJECT_ROOT / "docs"
    for page in sorted(docs.glob("*.md")):
        text = page.read_text()
        assert embed.render_page(text, page, docs / "studies") == text, f"rebuild docs/{page.name}"
