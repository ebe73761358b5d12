"""Copying a finished job of the same config from another study (ippal.pipeline.reuse)."""

from __future__ import annotations

import json
import os
from pathlib import Path

from omegaconf import OmegaConf

from ippal.pipeline.jobs import finished_job
from ippal.pipeline.reuse import copy_job, find_finished
from tests.conftest import compose_params


def _finished(folder: Path, params, shared: Path) -> None:
    """A finished job folder: params, results, a model file and a link to a shared stage."""
    (folder / "metrics").mkdir(parents=True)
    (folder / "data" / "models").mkdir(parents=True)
    (folder / "params.yaml").write_text(OmegaConf.to_yaml(params))
    (folder / "metrics" / "summary.json").write_text('{"auc": {"miou": 0.5}}')
    (folder / "metrics" / "evaluation.json").write_text('{"iterations": []}')
    (folder / "data" / "models" / "model_01.pt").write_bytes(b"weights")
    os.symlink(shared.resolve(), folder / "data" / "models" / "model_00")
    (folder / "job.json").write_text(json.dumps({"seconds": {"mission@0": 4.0}, "shared": ["pretrain"]}))


def test_the_same_config_is_found_in_another_study_and_copied(tmp_path):
    params = compose_params(["experiment=tiny", "seed=3"])
    shared = tmp_path / "sweeps" / "shared" / "pretrain-x" / "model_00"
    shared.mkdir(parents=True)
    source = tmp_path / "sweeps" / "planners" / "4-coverage-bald_mc-synthetic-s3"
    _finished(source, params, shared)
    other = tmp_path / "sweeps" / "planners" / "5-coverage-bald_mc-synthetic-s4"
    _finished(other, compose_params(["experiment=tiny", "seed=4"]), shared)
    unfinished = tmp_path / "sweeps" / "aaa" / "0-coverage-bald_mc-synthetic-s3"  # sorts first, no job.json
    _finished(unfinished, params, shared)
    (unfinished / "job.json").unlink()

    target = tmp_path / "sweeps" / "acquisition" / "0-coverage-bald_mc-synthetic-s3"
    (target / ".hydra").mkdir(parents=True)
    (target / "sweep.log").write_text("this sweep's log\n")
    (target / "data" / "half").mkdir(parents=True)  # left by an interrupted attempt
    relogged = OmegaConf.merge(params, {"tracking": {"enabled": False}})  # tracking does not count
    assert find_finished(relogged, tmp_path / "sweeps", target) == source
    assert find_finished(compose_params(["experiment=tiny", "seed=5"]), tmp_path / "sweeps", target) is None
    assert find_finished(params, tmp_path / "sweeps", source) is None, "never itself; the unfinished one is not"

    copy_job(source, target, relogged)
    assert finished_job(relogged, target)
    assert not (target / "data" / "half").exists(), "the interrupted attempt's files are gone"
    assert (target / ".hydra").is_dir() and (target / "sweep.log").read_text() == "this sweep's log\n"
    model = target / "data" / "models" / "model_01.pt"
    assert model.read_bytes() == b"weights"
    assert model.stat().st_ino == (source / "data" / "models" / "model_01.pt").stat().st_ino, "a hard link"
    assert (target / "data" / "models" / "model_00").resolve() == shared.resolve()
    assert OmegaConf.load(target / "params.yaml").tracking.enabled is False, "the job's own params.yaml"
    record = json.loads((target / "job.json").read_text())
    assert record["reused_from"] == "planners/4-coverage-bald_mc-synthetic-s3"
    assert record["seconds"] == {"mission@0": 4.0}
