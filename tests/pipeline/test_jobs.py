"""A sweep job ends its MLflow parent run with the job's outcome (before: left RUNNING for ever)."""

from __future__ import annotations

from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf

from ippal.core.errors import IppalError
from ippal.pipeline import jobs
from ippal.pipeline.chain import Step
from ippal.tracking.runs import tracked_step


def job_params(tmp_path: Path) -> OmegaConf:
    return OmegaConf.create(
        {
            "seed": 0,
            "planner": {"name": "coverage"},
            "tracking": {"enabled": True, "uri": f"sqlite:///{tmp_path / 'mlflow.db'}", "experiment": "jobs"},
        }
    )


def _tracked(name: str, fail: bool = False):
    def run(params, root):
        with tracked_step(params, root, name):
            if fail:
                raise IppalError(f"{name} failed")

    return Step(name, run)


def _parent_status(tmp_path: Path) -> str:
    client = MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("jobs").experiment_id], "tags.`ippal.step` = 'experiment'")
    assert len(runs) == 1
    return runs[0].info.status


@pytest.mark.parametrize(
    ("chain", "status"),
    [
        (["pretrain", "mission@0"], "FINISHED"),
        (["pretrain", "mission@0!"], "FAILED"),
    ],
)
def test_a_job_ends_its_parent_run_with_its_status(tmp_path, monkeypatch, chain, status):
    steps = [_tracked(name.rstrip("!"), fail=name.endswith("!")) for name in chain]
    monkeypatch.setattr(jobs, "steps", lambda params: iter(steps))
    params = job_params(tmp_path)
    if status == "FAILED":
        with pytest.raises(IppalError):
            jobs.run_job(params, tmp_path / "job")
    else:
        jobs.run_job(params, tmp_path / "job")
    assert _parent_status(tmp_path) == status


def test_a_job_failing_before_any_tracked_step_still_records_its_failure(tmp_path, monkeypatch):
    def broken(params, root):
        raise IppalError("the dataset folder is missing")

    monkeypatch.setattr(jobs, "steps", lambda params: iter([Step("tile_dataset", broken)]))
    with pytest.raises(IppalError):
        jobs.run_job(job_params(tmp_path), tmp_path / "job")
    assert _parent_status(tmp_path) == "FAILED"


def _finish(job: Path, params) -> None:
    """What a finished job leaves: its params.yaml, metrics/summary.json and, last, job.json."""
    (job / "metrics").mkdir(parents=True)
    (job / "params.yaml").write_text(OmegaConf.to_yaml(params, sort_keys=False))
    (job / "metrics" / "summary.json").write_text('{"auc": {"miou": 0.5}}')
    (job / jobs.JOB_RECORD).write_text("{}")


def test_a_finished_job_is_recognised_with_its_own_config_only(tmp_path):
    params = job_params(tmp_path)
    job = tmp_path / "job"
    _finish(job, params)
    assert jobs.finished_job(params, job)
    other_seed = OmegaConf.merge(params, {"seed": 1})
    assert not jobs.finished_job(other_seed, job), "a changed config runs again"
    moved_server = OmegaConf.merge(params, {"tracking": {"uri": "http://127.0.0.1:5000"}})
    assert jobs.finished_job(moved_server, job), "where it logs does not change a job's results"
    (job / jobs.JOB_RECORD).unlink()
    assert not jobs.finished_job(params, job), "killed before its record: runs again"


def test_a_job_run_to_the_end_writes_its_record_and_a_failed_one_does_not(tmp_path, monkeypatch):
    params = job_params(tmp_path)

    def summary(params, root):
        (root / "metrics").mkdir(exist_ok=True)
        (root / "metrics" / "summary.json").write_text("{}")

    monkeypatch.setattr(jobs, "steps", lambda params: iter([Step("evaluate", summary)]))
    jobs.run_job(params, tmp_path / "done")
    assert jobs.finished_job(params, tmp_path / "done")
    monkeypatch.setattr(jobs, "steps", lambda params: iter([Step("evaluate", summary), _tracked("retrain@0", True)]))
    with pytest.raises(IppalError):
        jobs.run_job(params, tmp_path / "failed")
    assert not jobs.finished_job(params, tmp_path / "failed")


def test_keys_added_at_the_earlier_behaviour_do_not_rerun_finished_jobs_or_move_shared_stages(tmp_path):
    """A job finished by code before the annotator, pseudo labels and cost axis existed is the same job under
    newer code with those keys at the values that compute what it computed; at any other value it is not."""
    from tests.conftest import compose_params

    params = compose_params(["experiment=tiny"])
    before = OmegaConf.to_container(params)
    for section, key in (("labelling", "tool"), ("labelling", "pseudo_labels"), ("evaluation", "cost_axis")):
        before[section].pop(key)
    before.pop("annotator")
    before["train"].pop("pseudo_label_weight")
    before["pretrain"]["train"].pop("pseudo_label_weight")
    job = tmp_path / "job"
    _finish(job, OmegaConf.create(before))
    assert jobs.finished_job(params, job)
    for change in (
        {"annotator": {"_target_": "ippal.labelling.annotators.RandomPixels", "name": "random"}},
        {"labelling": {"pseudo_labels": {"enabled": True}}},
        {"train": {"pseudo_label_weight": 0.5}},
    ):
        assert not jobs.finished_job(OmegaConf.merge(params, change), job), change
    old = OmegaConf.create(before)
    assert jobs.shared_key(params, "pretrain") == jobs.shared_key(old, "pretrain")
    assert jobs.shared_key(
        OmegaConf.merge(params, {"pretrain": {"train": {"pseudo_label_weight": 0.5}}}), "pretrain"
    ) != (jobs.shared_key(old, "pretrain"))
