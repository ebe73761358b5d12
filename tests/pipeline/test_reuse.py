"""Copying a finished job of the same config from another study (ippal.pipeline.reuse)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import yaml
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


def count_full_loads(monkeypatch) -> list[str]:
    """The job folder names of every full ``OmegaConf.load`` the reuse search makes from now on."""
    from ippal.pipeline import reuse

    loads: list[str] = []
    full = OmegaConf.load

    def counted(path):
        if isinstance(path, (str, Path)):
            loads.append(Path(path).parent.name)
        return full(path)

    monkeypatch.setattr(reuse.OmegaConf, "load", counted)
    return loads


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


def test_candidates_of_another_seed_or_planner_are_passed_over_without_the_full_comparison(tmp_path, monkeypatch):
    """The search reads every finished job's params.yaml: a fast YAML read of the identifying keys first, the
    OmegaConf comparison only for candidates that share them (and for a file the fast read cannot parse)."""

    shared = tmp_path / "shared"
    shared.mkdir()
    for n, overrides in enumerate((["seed=4"], ["planner=cmaes"], ["seed=3", "mission.budget_s=300"], ["seed=3"])):
        _finished(tmp_path / "sweeps" / "s" / f"{n}-job", compose_params(["experiment=tiny", *overrides]), shared)
    loads = count_full_loads(monkeypatch)
    target = tmp_path / "sweeps" / "t" / "0-job"
    assert find_finished(compose_params(["experiment=tiny", "seed=3"]), tmp_path / "sweeps", target).name == "3-job"
    assert loads == ["2-job", "3-job"], "seed 4 and cmaes skipped; the budget differs only in the full comparison"
    (tmp_path / "sweeps" / "s" / "3-job" / "params.yaml").write_text(": not yaml: [")
    loads.clear()
    with pytest.raises(yaml.YAMLError):  # unreadable by the fast read: the full comparison fails on it, as before
        find_finished(compose_params(["experiment=tiny", "seed=3"]), tmp_path / "sweeps", target)
    assert loads == ["2-job", "3-job"]


def test_an_index_of_finished_jobs_reads_each_folder_once_for_many_configs(tmp_path, monkeypatch):
    """A sweep's platform plan matches every job of its grid against every finished folder: FinishedJobs finds
    what a search per config finds (in the folders' order) and loads each candidate's params.yaml in full
    once, whatever the number of configs."""
    from ippal.pipeline import reuse

    shared = tmp_path / "shared"
    shared.mkdir()
    variants = (["seed=3"], ["seed=3", "mission.budget_s=300"], ["seed=4"], ["seed=3"])
    folders = []
    for n, overrides in enumerate(variants):
        folders.append(tmp_path / "sweeps" / "s" / f"{n}-job")
        _finished(folders[-1], compose_params(["experiment=tiny", *overrides]), shared)
    (folders[2] / "job.json").unlink()  # unfinished: never a match
    configs = [compose_params(["experiment=tiny", *o]) for o in (["seed=3"], ["seed=3", "mission.budget_s=300"])]
    expected = [list(reuse.matching_finished(c, folders)) for c in configs]
    assert expected == [[folders[0], folders[3]], [folders[1]]]

    loads = count_full_loads(monkeypatch)
    index = reuse.FinishedJobs(folders)
    assert [list(index.matching(c)) for c in [*configs, *configs]] == expected * 2
    assert sorted(loads) == ["0-job", "1-job", "3-job"], "each seed-3 candidate loaded once, the seed-4 one never"

    quick_reads = []
    quick = reuse._quick_identity
    monkeypatch.setattr(reuse, "_quick_identity", lambda path: quick_reads.append(path.parent.name) or quick(path))
    index = reuse.FinishedJobs(folders)
    first = index.matching(configs[0])
    assert next(first) == folders[0] and quick_reads == ["0-job"], "read only as far as the search goes"
    assert list(index.matching(configs[1])) == [folders[1]], "another search in between"
    assert list(first) == [folders[3]], "the first search goes on where it stopped, nothing missed"
    assert quick_reads == ["0-job", "1-job", "3-job"], "each folder read once"
