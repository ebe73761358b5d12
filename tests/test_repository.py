"""Repository hygiene: generated data and models are DVC outputs, never files in git."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True).stdout


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="not a git checkout")
def test_no_generated_data_is_tracked_by_git():
    tracked = [line for line in _git("ls-files", "data").splitlines() if Path(line).name != ".gitignore"]
    assert tracked == [], f"files under data/ are tracked by git (they belong to DVC): {tracked[:5]}"


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="not a git checkout")
@pytest.mark.parametrize("path", ["data/missions/mission_00/maps/hits.npy", "data/models/model_03/model.pt"])
def test_stage_outputs_are_ignored_by_git(path):
    # check-ignore exits 0 when the path is ignored; DVC refuses outputs that git tracks.
    result = subprocess.run(["git", "check-ignore", "-q", path], cwd=ROOT)
    assert result.returncode == 0, f"{path} is not ignored by git"
