"""A sweep job stopped midway (a lost session, a pre-empted node) resumes after its last finished step."""

from __future__ import annotations

import json
import shutil

import pytest

from ippal.pipeline import jobs
from ippal.pipeline.chain import steps
from tests.conftest import TINY_DATASET, TINY_TRAINING, compose_params

TINY_JOB = [*TINY_DATASET, *TINY_TRAINING, "num_missions=2", "mission.budget_s=120", "tracking.enabled=false"]


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    """A finished tiny job, run once for the module (tests copy it before changing anything)."""
    folder = tmp_path_factory.mktemp("resume") / "whole"
    jobs.run_job(compose_params(TINY_JOB), folder, log=lambda _: None)
    return folder


def test_a_stopped_job_runs_only_its_missing_steps_and_ends_where_a_whole_run_ends(whole, tmp_path):
    params = compose_params(TINY_JOB)

    # What a job killed during mission@1 leaves: the outputs of the steps before it, a half-written
    # temporary, no results, no job.json.
    stopped = tmp_path / "stopped"
    shutil.copytree(whole, stopped, symlinks=True)
    for rel in ("job.json", "metrics", "plots", "data/missions/mission_01", "data/pictures/mission_01"):
        path = stopped / rel
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    for rel in ("data/labelled/labelled_01", "data/models/model_02"):
        shutil.rmtree(stopped / rel)
    half = stopped / "data/missions/.mission_01.tmp-stopped"
    half.mkdir()
    recorded = json.loads((stopped / jobs.STEP_SECONDS).read_text())
    kept = ("tile_dataset", "pretrain", "mission@0", "label@0", "retrain@0")
    (stopped / jobs.STEP_SECONDS).write_text(json.dumps({k: recorded[k] for k in kept}))

    lines: list[str] = []
    jobs.run_job(params, stopped, log=lines.append)
    for stage in kept:
        assert f"[{stage}] done by an earlier attempt of this job (its outputs are in place): not run again" in lines
    ran = [line.split("]")[0][1:] for line in lines if line.endswith(" s")]
    assert ran == ["mission@1", "label@1", "retrain@1", "evaluate"]
    assert not half.exists(), "the stopped attempt's temporary is removed"
    for rel in ("metrics/evaluation.json", "metrics/summary.json", "data/missions/mission_01/path.json"):
        assert (stopped / rel).read_bytes() == (whole / rel).read_bytes(), rel
    record = json.loads((stopped / "job.json").read_text())
    assert record["resumed_after"] == list(kept)
    assert record["seconds"]["mission@0"] == recorded["mission@0"], "the earlier attempt's step times are kept"
    assert set(record["seconds"]) == {s.stage for s in steps(params)}


def test_nothing_is_resumed_from_another_config_or_without_resume(tmp_path):
    params = compose_params(TINY_JOB)
    folder = tmp_path / "job"
    folder.mkdir()
    todo = list(steps(params))
    assert jobs.steps_done_before(params, folder, todo) == {}, "no params.yaml: a first attempt"
    other = compose_params([*TINY_JOB, "seed=7"])
    (folder / "params.yaml").write_text(jobs.OmegaConf.to_yaml(other))
    (folder / "data" / "world").mkdir(parents=True)  # whatever the other config's attempt left
    assert jobs.steps_done_before(params, folder, todo) == {}


def test_an_attempt_of_another_platform_is_not_resumed_and_its_outputs_go(whole, tmp_path):
    """A stopped attempt made on another machine (its platform.json): none of its steps count, its outputs
    are removed before this attempt runs (so that stopping this one in turn cannot resume them), and the
    job's platform is this machine's."""
    from ippal.config.platform import LEGACY, here, key

    params = compose_params(TINY_JOB)
    folder = tmp_path / "job"
    shutil.copytree(whole, folder, symlinks=True)
    todo = list(steps(params))
    assert key(json.loads((folder / jobs.STEP_PLATFORM).read_text())) == here()
    assert len(jobs.steps_done_before(params, folder, todo)) == len(todo) - 1, "every step but evaluate"
    (folder / "job.json").unlink()
    (folder / jobs.STEP_PLATFORM).write_text(json.dumps(LEGACY))
    assert jobs.steps_done_before(params, folder, todo) == {}
    marker = folder / "data" / "missions" / "left-by-the-other-machine"
    marker.write_text("")
    lines: list[str] = []
    jobs.run_job(params, folder, log=lines.append)
    assert any("an earlier attempt ran on another platform" in line for line in lines)
    assert not any("done by an earlier attempt" in line for line in lines) and not marker.exists()
    assert key(json.loads((folder / "job.json").read_text())["platform"]) == here()


def test_a_folder_holding_another_finished_job_is_cleared_before_the_job_runs(whole, tmp_path, monkeypatch):
    """Two presets into one sweep folder can give two configs the same job folder. The other job's record,
    results and later steps' outputs go before this job writes its params.yaml: a stop midway must not
    leave a folder that counts as this job finished (the other's job.json and metrics beside this job's
    params.yaml), nor its outputs as this job's steps done."""
    from ippal.pipeline.jobs import finished_job

    params = compose_params([*TINY_JOB, "seed=7"])
    folder = tmp_path / "job"
    shutil.copytree(whole, folder, symlinks=True)
    todo = list(steps(params))
    left = folder / "data" / "missions" / "left-by-the-other-job"
    left.write_text("")

    def stopped(*args, **kwargs):
        raise KeyboardInterrupt  # the session ends before this job's first step is done

    lines: list[str] = []
    monkeypatch.setattr(jobs, "run_steps", stopped)
    with pytest.raises(KeyboardInterrupt):
        jobs.run_job(params, folder, log=lines.append)
    assert any("the folder holds another job" in line for line in lines)
    assert not (folder / "job.json").exists() and not (folder / "metrics").exists() and not left.exists()
    assert not finished_job(params, folder), "the other job's results do not count as this one's"
    assert jobs.steps_done_before(params, folder, todo) == {}
    assert finished_job(compose_params(TINY_JOB), whole), "the source folder is untouched"

    # Such a folder left by the code before this fix: the other job's record and metrics beside this
    # job's params.yaml. It is neither finished nor collected.
    from ippal.report.records import collect

    mixed = tmp_path / "sweep" / "0-mixed"
    shutil.copytree(whole, mixed, symlinks=True)
    (mixed / "params.yaml").write_text(jobs.OmegaConf.to_yaml(params))
    assert jobs.job_complete(mixed) and not finished_job(params, mixed), "its files, but not this job's"
    shutil.copytree(whole, tmp_path / "sweep" / "1-whole", symlinks=True)
    assert [p.name for p in collect(tmp_path / "sweep", tmp_path / "records")] == [
        p.name for p in collect(whole.parent, tmp_path / "only_whole")
    ], "only the whole job is collected"
