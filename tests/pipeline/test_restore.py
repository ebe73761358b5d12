"""Restoring a job from its committed record when its folder is gone (ippal.pipeline.restore)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from ippal.config.results import ADDED_AT_EARLIER_BEHAVIOUR, results_digest
from ippal.core.errors import DataError
from ippal.pipeline.jobs import finished_job
from ippal.pipeline.restore import find_recorded, record_overrides, restore_job
from ippal.report.records import record_of
from tests.conftest import compose_params

ROWS = [
    {"iteration": 0, "labelled_images": 0, "miou": 0.3, "per_class_iou": {"a": 0.3}},
    {"iteration": 1, "labelled_images": 9, "miou": 0.4, "per_class_iou": {"a": 0.4}},
]


def _record(path: Path, params, **extra) -> Path:
    data = {
        "job": "3-coverage-bald_mc-synthetic-s3",
        "config": {"planner": "coverage", "acquisition": "bald_mc", "dataset": "synthetic", "seed": 3},
        "iterations": ROWS,
        "summary": {"auc": {"miou": 0.35}, "final": {"miou": 0.4}},
        "seconds": {"job": 120.5, "shared": {"pretrain-abc": 300.0}},
        "threads": 2,
        "results_digest": results_digest(params),
        **extra,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))
    return path


def test_the_digest_follows_the_results_config():
    params = compose_params(["experiment=tiny", "seed=3"])
    assert results_digest(OmegaConf.merge(params, {"tracking": {"enabled": False}})) == results_digest(params)
    assert results_digest(compose_params(["experiment=tiny", "seed=4"])) != results_digest(params)
    older = OmegaConf.to_container(params)
    del older["evaluation"]["cost_axis"]  # a key added at the value that computes what came before
    assert "evaluation.cost_axis" in ADDED_AT_EARLIER_BEHAVIOUR
    assert results_digest(OmegaConf.create(older)) == results_digest(params)


def test_a_record_of_another_study_is_restored_as_a_copy(tmp_path):
    params = compose_params(["experiment=tiny", "seed=3", "tracking.enabled=false"])
    records = tmp_path / "docs" / "studies"
    _record(records / "aaa" / "jobs" / "other.json", compose_params(["experiment=tiny", "seed=4"]))
    source = _record(records / "planners" / "jobs" / "coverage-s3.json", params)
    assert find_recorded(params, records) == source
    assert find_recorded(compose_params(["experiment=tiny", "seed=5"]), records) is None
    assert find_recorded(params, tmp_path / "absent") is None

    target = tmp_path / "sweeps" / "acquisition" / "0-coverage-bald_mc-synthetic-s3"
    (target / ".hydra").mkdir(parents=True)
    (target / "data" / "half").mkdir(parents=True)  # left by an interrupted attempt
    restore_job(source, target, params)
    assert finished_job(params, target)
    assert not (target / "data").exists() and (target / ".hydra").is_dir()
    for plot in ("active_learning.png", "per_class_iou.png"):
        assert (target / "plots" / plot).stat().st_size > 5_000, plot
    written = json.loads((target / "job.json").read_text())
    assert written["reused_from"] == "planners/3-coverage-bald_mc-synthetic-s3"
    assert written["restored_from"] == str(source)
    record = record_of(target)
    assert record.rows == ROWS and record.summary["final"]["miou"] == 0.4
    assert (record.seconds, record.shared_seconds, record.threads) == (120.5, {"pretrain-abc": 300.0}, 2)
    assert record.results_digest == results_digest(params) and record.reused_from == written["reused_from"]


def test_a_copy_restored_names_the_job_that_ran_and_its_own_study_none(tmp_path):
    params = compose_params(["experiment=tiny", "seed=3", "tracking.enabled=false"])
    records = tmp_path / "studies"
    copied = _record(records / "acquisition" / "jobs" / "c.json", params, reused_from="planners/3-coverage-x")
    target = tmp_path / "sweeps" / "robustness" / "0-coverage-bald_mc-synthetic-s3"
    restore_job(copied, target, params)
    assert json.loads((target / "job.json").read_text())["reused_from"] == "planners/3-coverage-x"
    own = _record(tmp_path / "own" / "acquisition" / "jobs" / "o.json", params)
    again = tmp_path / "sweeps" / "acquisition" / "3-coverage-bald_mc-synthetic-s3"
    restore_job(own, again, params)
    assert "reused_from" not in json.loads((again / "job.json").read_text()), "its own study's job"


def test_a_job_is_restored_from_its_own_studys_record_before_another_studys_copy(tmp_path):
    """Two records with one digest: the study that ran the job and a study that copied it (sorted first).
    The job of the first study is restored from its own record, so it is not named a copy of itself."""
    params = compose_params(["experiment=tiny", "seed=3", "tracking.enabled=false"])
    records = tmp_path / "studies"
    copy = _record(records / "acquisition" / "jobs" / "c.json", params, reused_from="planners/3-coverage-x")
    own = _record(records / "planners" / "jobs" / "o.json", params)
    assert find_recorded(params, records) == copy, "without a study: the first by path"
    assert find_recorded(params, records, study="planners") == own
    assert find_recorded(params, records, study="acquisition") == copy
    assert find_recorded(params, records, study="robustness") == copy, "a third study: the first by path"
    target = tmp_path / "sweeps" / "planners" / "3-coverage-bald_mc-synthetic-s3"
    restore_job(find_recorded(params, records, study=target.parent.name), target, params)
    assert "reused_from" not in json.loads((target / "job.json").read_text())


def test_a_record_without_evaluation_rows_is_named_and_nothing_is_removed(tmp_path):
    params = compose_params(["experiment=tiny", "seed=3", "tracking.enabled=false"])
    broken = _record(tmp_path / "studies" / "planners" / "jobs" / "hand-edited.json", params)
    data = json.loads(broken.read_text())
    del data["iterations"]
    broken.write_text(json.dumps(data))
    target = tmp_path / "sweeps" / "planners" / "3-coverage-bald_mc-synthetic-s3"
    (target / "data").mkdir(parents=True)
    with pytest.raises(DataError, match=r"hand-edited\.json.*'iterations'"):
        restore_job(broken, target, params)
    assert (target / "data").is_dir(), "an unreadable record must not clear the job folder"


def test_a_records_factors_become_the_overrides_that_select_its_job():
    config = {
        "planner": "cmaes",
        "acquisition": "entropy",
        "dataset": "dubai",
        "seed": 2,
        "pretrain.seed": 2,
        "mapping.informed_prior": False,
        "evaluation.inference": "deterministic",
    }
    assert record_overrides(config) == [
        "planner=cmaes",
        "acquisition=entropy",
        "dataset=dubai",
        "seed=2",
        "mapping.informed_prior=false",
    ]
    assert "pretrain.seed=0" in record_overrides({**config, "pretrain.seed": 0})
