"""Stale results in a scratch clone: editing code makes DVC re-run exactly the stages that run it.

The session's tiny chain (tests/integration/conftest.py, shared with test_chain.py) is used; every
test edits the clone, looks at ``dvc status`` / ``dvc repro`` and restores what it changed. The stages
import the clone's own ``src/`` (``env()`` in test_chain.py), so an edit there is what the stages run.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from ippal.config.params import load_params
from ippal.pipeline.stage_deps import read_stages, rel_files, stage_closure
from tests.integration.test_chain import dvc

FLIGHT = "src/ippal/uav/flight.py"
METRICS = "src/ippal/learning/metrics.py"
SLOWER = (
    "v, a = dynamics.max_velocity_mps, dynamics.max_acceleration_mps2",
    "v, a = dynamics.max_velocity_mps / 2, dynamics.max_acceleration_mps2",
)
"""Halve the speed used for flight times: missions get fewer images under the same budget."""


@pytest.fixture
def clone(project) -> Path:
    """The session's tiny chain (tests/integration/conftest.py), up to date; each test restores it."""
    assert changed_stages(project) == {}
    return project


def changed_stages(project: Path) -> dict[str, list]:
    result = dvc(["status", "--json"], project)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout or "{}")


def stages_running(project: Path, rel: str) -> set[str]:
    """The stage instances (``mission@0``, ...) whose import closure holds ``rel``."""
    n = int(load_params(project / "params.yaml").num_missions)
    names = set()
    for stage in read_stages(project):
        if rel in rel_files(project, stage_closure(project, stage)):
            names |= {f"{stage.name}@{i}" for i in range(n)} if stage.foreach else {stage.name}
    return names


@contextmanager
def edited(project: Path, rel: str, old: str | None = None, new: str | None = None) -> Iterator[None]:
    """``rel`` with ``old`` replaced by ``new`` (or a comment appended), restored byte for byte afterwards."""
    path = project / rel
    original = path.read_bytes()
    text = original.decode()
    if old is None:
        text += "# edited by a test\n"
    else:
        assert old in text, f"{rel} no longer contains {old!r}: update the test"
        text = text.replace(old, new or "")
    path.write_text(text)
    try:
        yield
    finally:
        path.write_bytes(original)


def test_editing_metrics_makes_evaluate_stale(clone):
    with edited(clone, METRICS):
        changed = changed_stages(clone)
    assert "evaluate" in changed, changed
    assert set(changed) == stages_running(clone, METRICS)
    (entry,) = changed["evaluate"]
    assert list(entry) == ["changed deps"]
    assert all(dep == METRICS or METRICS.startswith(f"{dep}/") for dep in entry["changed deps"]), entry
    assert changed_stages(clone) == {}, "restoring the file must make everything up to date again"


def test_editing_flight_makes_only_the_missions_stale(clone):
    with edited(clone, FLIGHT, *SLOWER):
        changed = changed_stages(clone)
    assert set(changed) == {"mission@0", "mission@1"}, changed
    assert set(changed) == stages_running(clone, FLIGHT)
    assert changed_stages(clone) == {}


def test_leftover_temporaries_are_ignored_and_removed(clone):
    """A kill while writing model_02 left `.model_02.tmp-*`: no hash changes, and retrain@1 removes it."""
    models = clone / "data/models"
    leftover = models / ".model_02.tmp-k1ll3d"
    leftover.mkdir()
    (leftover / "model.pt").write_bytes(b"half a checkpoint")
    (models / ".model_02.old-4242").mkdir()
    cache = clone / "src/ippal/learning/__pycache__"
    cache.mkdir(exist_ok=True)
    (cache / "metrics.cpython-311.pyc").write_bytes(b"bytecode")
    try:
        assert changed_stages(clone) == {}, "temporaries and bytecode must not enter DVC's hashes"
        result = dvc(["repro", "--force", "--single-item", "retrain@1"], clone)
        assert result.returncode == 0, result.stderr[-3000:]
        assert not leftover.exists() and not (models / ".model_02.old-4242").exists()
        assert changed_stages(clone) == {}
    finally:
        for path in (leftover, models / ".model_02.old-4242", cache):
            shutil.rmtree(path, ignore_errors=True)


def mission_outputs(project: Path) -> dict[str, bytes]:
    folders = [project / "data/missions", project / "data/pictures"]
    return {
        p.relative_to(project).as_posix(): p.read_bytes()
        for folder in folders
        for p in sorted(folder.rglob("*"))
        if p.is_file() and "mission_" in p.as_posix()
    }


@pytest.mark.slow
def test_run_cache_never_brings_back_results_of_other_code(clone):
    """Defect 7a: edit flight.py -> the missions re-run; revert -> the original results come back."""
    before = mission_outputs(clone)
    lock = (clone / "dvc.lock").read_text()
    images = json.loads((clone / "data/missions/mission_00/metrics.json").read_text())["images"]
    try:
        with edited(clone, FLIGHT, *SLOWER):
            result = dvc(["repro"], clone)
            assert result.returncode == 0, result.stderr[-3000:]
            assert "Running stage 'mission@0'" in result.stdout, result.stdout[-3000:]
            slower = json.loads((clone / "data/missions/mission_00/metrics.json").read_text())["images"]
            assert slower < images, (slower, images)
            assert changed_stages(clone) == {}
        result = dvc(["repro"], clone)
        assert result.returncode == 0, result.stderr[-3000:]
        assert mission_outputs(clone) == before
        assert (clone / "dvc.lock").read_text() == lock
        assert changed_stages(clone) == {}
    finally:
        if (clone / "dvc.lock").read_text() != lock:  # leave the shared clone as the fixture made it
            dvc(["repro"], clone)
