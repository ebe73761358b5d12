"""Stamping platforms on records and job folders made before platforms were recorded."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ippal.config.platform import LEGACY, here, key
from ippal.core.errors import DataError
from ippal.pipeline.platforms import main, stamp_here, stamp_legacy


def _record(path: Path, seed: int, miou: float, acquisition: str = "bald_mc", platform: dict | None = None) -> None:
    data = {
        "job": path.stem,
        "config": {
            "planner": "cmaes",
            "acquisition": acquisition,
            "dataset": "synthetic",
            "seed": seed,
            "pretrain.enabled": True,
            "pretrain.seed": seed,
            "evaluation.inference": "deterministic",
        },
        "iterations": [{"iteration": 0, "labelled_images": 0, "miou": miou, "accuracy": 0.6, "f1": 0.5, "ece": 0.1}],
    }
    if platform is not None:
        data["platform"] = platform
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))


def test_records_of_one_pretraining_with_one_start_get_the_legacy_platform(tmp_path):
    jobs = tmp_path / "study_a" / "jobs"
    _record(jobs / "a.json", 0, 0.392)
    _record(jobs / "b.json", 0, 0.392 + 1e-10, "bald_ensemble")  # the same network summed in another order
    _record(tmp_path / "study_b" / "jobs" / "c.json", 1, 0.41)  # another seed: another network
    mine = {"cpu_model": "AMD EPYC", "isa": [], "torch": "x"}
    _record(jobs / "d.json", 0, 0.50, platform=mine)  # stamped already: left as it is (and not compared)
    changed = stamp_legacy(tmp_path)
    assert sorted(p.name for p in changed) == ["a.json", "b.json", "c.json"]
    for name in ("a", "b"):
        assert json.loads((jobs / f"{name}.json").read_text())["platform"] == LEGACY
    assert json.loads((jobs / "d.json").read_text())["platform"] == mine
    assert stamp_legacy(tmp_path) == [], "nothing left to stamp"


def test_two_starts_of_one_pretraining_are_refused_and_nothing_is_stamped(tmp_path):
    jobs = tmp_path / "study_a" / "jobs"
    _record(jobs / "a.json", 0, 0.392)
    _record(jobs / "b.json", 0, 0.449)  # another machine's pre-trained network
    with pytest.raises(DataError, match="not one platform's records") as raised:
        stamp_legacy(tmp_path)
    assert "b.json" in str(raised.value) and "a.json" in str(raised.value)
    assert all("platform" not in json.loads(p.read_text()) for p in jobs.glob("*.json"))
    assert main(["legacy", str(tmp_path)]) == 2


def test_run_jobs_and_shared_stages_get_this_machines_platform_copies_and_restores_do_not(tmp_path):
    sweeps = tmp_path / "sweeps"
    for name, record in [
        ("run", {"seconds": {}}),
        ("copy", {"seconds": {}, "reused_from": "other/run"}),
        ("restored", {"seconds": {}, "restored_from": "docs/studies/x/jobs/r.json"}),
    ]:
        (sweeps / "study" / name).mkdir(parents=True)
        (sweeps / "study" / name / "job.json").write_text(json.dumps(record))
    (sweeps / "shared" / "pretrain-abc").mkdir(parents=True)
    (sweeps / "shared" / "pretrain-abc" / "complete.json").write_text(json.dumps({"stage": "pretrain", "seconds": 1}))
    changed = stamp_here(sweeps)
    assert sorted(p.parent.name for p in changed) == ["pretrain-abc", "run"]
    stamped = json.loads((sweeps / "study" / "run" / "job.json").read_text())["platform"]
    assert key(stamped) == here() and stamped["platform_stamped"]
    assert "platform" not in json.loads((sweeps / "study" / "copy" / "job.json").read_text())
    assert stamp_here(sweeps) == []


def test_a_seed_takes_the_platform_all_its_jobs_have_else_runs_here():
    from ippal.pipeline.platform_plan import decide

    available = {
        0: [{"xeon", "here"}, {"xeon"}],  # every job has the Xeon's results
        1: [{"here", "xeon"}, {"here"}],  # every job has this machine's: it is preferred
        2: [{"xeon"}, set()],  # a job to run: the seed runs here
        3: [{"None"}, {"None"}],  # results of no recorded platform form no group
    }
    assert decide(available, "here") == {0: "xeon", 1: "here", 2: "here", 3: "here"}
    # where two platforms qualify, the study's own results decide: a rebuilt study keeps its numbers
    both = {0: [{"xeon", "here"}, {"xeon", "here"}]}
    assert decide(both, "here") == {0: "here"}
    assert decide(both, "here", own={0: [{"xeon"}, {"xeon"}]}) == {0: "xeon"}
    assert decide(both, "here", own={0: [{"xeon"}, set()]}) == {0: "here"}, "own results of only some jobs"
