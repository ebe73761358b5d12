"""scripts/collect_studies.sh in a scratch git checkout, with a stub ``python`` that writes what the collect and
the rebuild would: it commits the new records with the reports they give and nothing else."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.conftest import PROJECT_ROOT

STUB = """#!/bin/sh
# python -m ippal.report.study --collect SWEEP DEST | --all ROOT | --cost pixels STUDY
case "$3" in
  --collect) mkdir -p "$5/jobs"; for job in "$4"/*.json; do [ -e "$job" ] && cp "$job" "$5/jobs/"; done
             ls "$5/jobs" > "$5/report.md" ;;
  --all) [ -e FAIL_REBUILD ] && { echo "rebuild failed" >&2; exit 1; }
         for d in "$4"/*/; do ls "$d/jobs" > "$d/report.md"; done
         ls "$4"/*/jobs > docs/findings.md; echo "{}" > docs/findings.json
         sed -i "s/^table:.*/table: $(ls "$4"/*/jobs/*.json | wc -l)/" docs/planning.md ;;
esac
"""


def git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=repo, check=True, capture_output=True, text=True).stdout


@pytest.fixture
def repo(tmp_path: Path) -> Path:
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    repo = tmp_path / "checkout"
    (repo / "scripts").mkdir(parents=True)
    shutil.copy(PROJECT_ROOT / "scripts" / "collect_studies.sh", repo / "scripts")
    (repo / ".venv" / "bin").mkdir(parents=True)
    (repo / ".venv" / "bin" / "activate").write_text(f'PATH="{tmp_path / "bin"}:$PATH"\n')
    (tmp_path / "bin").mkdir()
    (tmp_path / "bin" / "python").write_text(STUB)
    (tmp_path / "bin" / "python").chmod(0o755)
    (repo / "docs" / "studies" / "study_x" / "jobs").mkdir(parents=True)
    (repo / "docs" / "studies" / "study_x" / "jobs" / "a.json").write_text("{}")
    (repo / "docs" / "studies" / "study_x" / "report.md").write_text("a.json\n")
    (repo / "docs" / "findings.md").write_text("")
    (repo / "docs" / "findings.json").write_text("{}\n")
    (repo / "docs" / "planning.md").write_text("prose\ntable: 1\n")
    (repo / "other.txt").write_text("first\n")
    (repo / "src" / "ippal" / "report").mkdir(parents=True)
    (repo / "src" / "ippal" / "report" / "study.py").write_text("# report code\n")
    (repo / ".gitignore").write_text(".venv/\n")
    git(repo, "init", "-q")
    git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "add", "-A")
    git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "start")
    (tmp_path / "sweeps" / "study_x").mkdir(parents=True)
    return repo


def collect(repo: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t"}
    env |= {"GIT_COMMITTER_NAME": "t", "GIT_COMMITTER_EMAIL": "t@t"}
    script = repo / "scripts" / "collect_studies.sh"
    return subprocess.run(
        ["bash", str(script), str(repo.parent / "sweeps"), "0"], capture_output=True, text=True, env=env, check=True
    )


def test_new_records_are_committed_with_their_reports_and_nothing_staged_by_hand(repo):
    (repo.parent / "sweeps" / "study_x" / "b.json").write_text("{}")
    (repo / "other.txt").write_text("an edit staged by hand\n")
    git(repo, "add", "other.txt")
    collect(repo)
    assert git(repo, "log", "--format=%s", "-1").startswith("study records: 1 collected")
    committed = set(git(repo, "show", "--name-only", "--format=", "HEAD").split())
    assert committed == {
        "docs/studies/study_x/jobs/b.json",
        "docs/studies/study_x/report.md",
        "docs/findings.md",
        "docs/planning.md",
    }
    assert git(repo, "show", "HEAD:docs/planning.md") == "prose\ntable: 2\n"
    assert git(repo, "diff", "--cached", "--name-only").split() == ["other.txt"], "still staged, not committed"


def test_a_hand_edit_of_planning_md_is_not_committed(repo):
    (repo.parent / "sweeps" / "study_x" / "b.json").write_text("{}")
    (repo / "docs" / "planning.md").write_text("prose edited by hand\ntable: 1\n")
    result = collect(repo)
    assert "docs/planning.md holds an edit by hand" in result.stderr
    committed = set(git(repo, "show", "--name-only", "--format=", "HEAD").split())
    assert "docs/studies/study_x/jobs/b.json" in committed and "docs/planning.md" not in committed
    assert (repo / "docs" / "planning.md").read_text() == "prose edited by hand\ntable: 2\n", "the table rebuilt"


def test_no_new_record_no_commit(repo):
    (repo / "docs" / "studies" / "study_x" / "report.md").write_text("an edit the rebuild undoes\n")
    collect(repo)
    assert git(repo, "log", "--format=%s").split("\n")[0] == "start"
    assert (repo / "docs" / "studies" / "study_x" / "report.md").read_text() == "a.json\n"


def test_records_wait_while_the_report_code_is_uncommitted(repo):
    """A report built from code no commit holds could not be rebuilt from the commit that holds it."""
    (repo.parent / "sweeps" / "study_x" / "b.json").write_text("{}")
    (repo / "src" / "ippal" / "report" / "study.py").write_text("# report code, edited\n")
    result = collect(repo)
    assert "src/ippal/report holds uncommitted changes: 1 records not committed" in result.stderr
    assert git(repo, "log", "--format=%s").split("\n")[0] == "start"
    git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-am", "report code")
    collect(repo)
    assert git(repo, "log", "--format=%s", "-1").startswith("study records: 1 collected")


def test_a_failed_rebuild_commits_nothing_and_the_loop_goes_on(repo):
    """A report error (as on 2026-12-24, a group of one seed) must not end the loop beside the queue: the
    records wait in the working tree, and the next round that rebuilds commits them."""
    (repo.parent / "sweeps" / "study_x" / "b.json").write_text("{}")
    (repo / "FAIL_REBUILD").write_text("")
    result = collect(repo)  # check=True: the script ends normally
    assert "rebuilding the reports failed (its error above): 1 records not committed" in result.stderr
    assert git(repo, "log", "--format=%s").split("\n")[0] == "start"
    (repo / "FAIL_REBUILD").unlink()
    collect(repo)
    assert git(repo, "log", "--format=%s", "-1").startswith("study records: 1 collected")
