"""Sweeps: parallel Hydra jobs (joblib), submitit's local mode, MLflow layout, the comparison report."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from ippal.pipeline.label_cost import ROW_KEYS
from ippal.report.comparison import summarise
from ippal.report.sweep import write_report


def sweep_command(*overrides: str) -> list[str]:
    """``python -m ippal.sweep -m experiment=tiny`` with ``overrides``."""
    return [sys.executable, "-m", "ippal.sweep", "-m", "experiment=tiny", *overrides]


def sweep_env(project_root: Path, **extra: str) -> dict[str, str]:
    """The sweep's environment: this checkout's conf/ (the sweep runs elsewhere), no outer MLflow URI."""
    env = {**os.environ, "IPPAL_ROOT": str(project_root), "MLFLOW_DISABLE_TELEMETRY": "true", "DO_NOT_TRACK": "true"}
    env.pop("MLFLOW_TRACKING_URI", None)
    return {**env, **extra}


def sweep(project_root: Path, cwd: Path, *overrides: str, timeout: int = 600) -> subprocess.CompletedProcess:
    return subprocess.run(
        sweep_command(*overrides),
        cwd=cwd,
        env=sweep_env(project_root),
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture(scope="module")
def parallel_sweep(project_root, tmp_path_factory):
    cwd = tmp_path_factory.mktemp("sweep")
    result = sweep(
        project_root,
        cwd,
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        "planner=coverage,global_random",
        "seed=0,1",
        "sweep.name=pair",
    )
    assert result.returncode == 0, result.stderr[-4000:]
    (cwd / "console.txt").write_text(result.stderr)
    return cwd


def test_jobs_log_to_the_console_and_their_log_file(parallel_sweep):
    """ippal's INFO lines reach the console (prefixed with time and job number) and <job>/sweep.log."""
    console = (parallel_sweep / "console.txt").read_text()
    for n in range(4):
        assert re.search(rf"^\[\d\d:\d\d:\d\d #{n}\] mission 1: \d+ images, ", console, re.M), n
        assert re.search(rf"^\[\d\d:\d\d:\d\d #{n}\] \[evaluate\] \d+\.\d s$", console, re.M), n
    assert "Creating initial MLflow database tables" not in console, "third-party INFO stays out"
    job = parallel_sweep / "sweeps" / "pair" / "2-global_random-bald_mc-synthetic-s0"
    log = (job / "sweep.log").read_text()
    assert "[ippal.pipeline.mission][INFO] mission 0: " in log and "[ippal.pipeline.jobs][INFO] [evaluate]" in log
    assert "[ippal.pipeline.retrain][INFO] retrain 1: " in log
    assert not [line for line in log.splitlines() if "][INFO]" in line and "][ippal." not in line]


def test_parallel_jobs_each_get_a_folder_and_the_report_is_written(parallel_sweep):
    folder = parallel_sweep / "sweeps" / "pair"
    jobs = sorted(p.name for p in folder.iterdir() if p.is_dir())
    assert jobs == [
        "0-coverage-bald_mc-synthetic-s0",
        "1-coverage-bald_mc-synthetic-s1",
        "2-global_random-bald_mc-synthetic-s0",
        "3-global_random-bald_mc-synthetic-s1",
    ]
    for job in jobs:
        summary = json.loads((folder / job / "metrics" / "summary.json").read_text())
        assert summary["labelled_images"] > 0
        # CPU results depend on the thread count; joblib gives each of its 2 workers half of the cores.
        threads = json.loads((folder / job / "job.json").read_text())["threads"]
        wanted = os.environ.get("OMP_NUM_THREADS", "")
        assert threads == (int(wanted) if wanted.isdigit() else max(1, len(os.sched_getaffinity(0)) // 2)), job
    report = (folder / "report.md").read_text()
    assert "coverage / bald_mc" in report and "global_random / bald_mc" in report
    assert (folder / "report.png").stat().st_size > 10_000
    assert len(list((parallel_sweep / "sweeps" / "shared").glob("pretrain-*"))) == 1, "pre-training shared"


def test_a_job_finished_in_another_study_is_copied_not_run(project_root, parallel_sweep):
    """Another study holding two of the pair's jobs (tracking aside, the same config): copied in seconds, each
    with a parent run of its own in the new study's MLflow experiment, also a copy made with tracking off."""
    first = sweep(
        project_root, parallel_sweep, "planner=coverage", "seed=1", "sweep.name=again", "tracking.enabled=false"
    )
    assert first.returncode == 0, first.stderr[-3000:]
    assert "the same config finished in" in first.stderr and "copied, not run again" in first.stderr
    assert "[mission]" not in first.stderr and "mission 0:" not in first.stderr, "nothing ran"
    source = parallel_sweep / "sweeps" / "pair" / "1-coverage-bald_mc-synthetic-s1"
    copy = parallel_sweep / "sweeps" / "again" / "0-coverage-bald_mc-synthetic-s1"
    assert json.loads((copy / "job.json").read_text())["reused_from"] == "pair/1-coverage-bald_mc-synthetic-s1"
    assert (copy / "metrics/evaluation.json").read_text() == (source / "metrics/evaluation.json").read_text()
    assert "tracking:\n  enabled: false" in (copy / "params.yaml").read_text(), "the job's own params.yaml"
    # Tracking on: seed 1 finished before (its MLflow parent is made now), seed 0 is copied and logged.
    overrides = ("planner=coverage", "seed=1,0", "sweep.name=again")
    second = sweep(project_root, parallel_sweep, *overrides)
    assert "finished before with this config" in second.stderr and "copied, not run again" in second.stderr
    client = MlflowClient(f"sqlite:///{parallel_sweep / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("again").experiment_id

    def parents() -> dict[str, object]:
        runs = client.search_runs([experiment])
        children = [r for r in runs if r.data.tags.get("mlflow.parentRunId")]
        assert {r.data.tags.get("ippal.step") for r in children} == {"copied"}
        assert len(children) == 2, "one copied run per copied job, however often the sweep runs"
        return {r.data.tags["ippal.reused_from"]: r for r in runs if r.data.tags.get("ippal.step") == "experiment"}

    logged = parents()
    assert set(logged) == {"pair/0-coverage-bald_mc-synthetic-s0", "pair/1-coverage-bald_mc-synthetic-s1"}
    for name, parent in logged.items():
        folder = parallel_sweep / "sweeps" / name
        summary = json.loads((folder / "metrics/summary.json").read_text())
        assert parent.info.status == "FINISHED"
        assert parent.data.metrics["final/miou"] == pytest.approx(summary["final"]["miou"])
        rows = json.loads((folder / "metrics/evaluation.json").read_text())["iterations"]
        history = client.get_metric_history(parent.info.run_id, "test/miou")
        assert {m.step: m.value for m in history} == {r["labelled_images"]: pytest.approx(r["miou"]) for r in rows}
        assert len(history) == len(rows)
    third = sweep(project_root, parallel_sweep, *overrides)
    assert third.stderr.count("finished before with this config") == 2, third.stderr[-3000:]
    parents()


def test_a_job_finished_before_label_costs_were_recorded_is_copied_and_logged(project_root, parallel_sweep, tmp_path):
    """A source job whose results hold no label cost (evaluate of an earlier version: no ``labelled_pixels``
    in its rows, no pixel AUC) is copied with tracking on; a copy that fails for another reason is named
    in the log when it fails, not only at the end of the sweep."""
    import shutil

    source = parallel_sweep / "sweeps" / "pair" / "0-coverage-bald_mc-synthetic-s0"
    older = tmp_path / "sweeps" / "older" / source.name
    shutil.copytree(source, older, symlinks=True)
    evaluation = json.loads((older / "metrics" / "evaluation.json").read_text())
    assert all(set(ROW_KEYS) <= set(r) for r in evaluation["iterations"])
    evaluation["iterations"] = [{k: v for k, v in r.items() if k not in ROW_KEYS} for r in evaluation["iterations"]]
    (older / "metrics" / "evaluation.json").write_text(json.dumps(evaluation))
    summary = json.loads((older / "metrics" / "summary.json").read_text())
    for key in (*ROW_KEYS, "auc_pixels"):
        summary.pop(key)
    (older / "metrics" / "summary.json").write_text(json.dumps(summary))

    copied = sweep(project_root, tmp_path, "planner=coverage", "seed=0", "sweep.name=newer")
    assert copied.returncode == 0, copied.stderr[-3000:]
    assert "copied, not run again" in copied.stderr
    client = MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    (parent,) = client.search_runs(
        [client.get_experiment_by_name("newer").experiment_id], "tags.`ippal.step` = 'experiment'"
    )
    assert parent.info.status == "FINISHED" and parent.data.tags["ippal.reused_from"] == f"older/{source.name}"
    assert parent.data.metrics["final/miou"] == pytest.approx(summary["final"]["miou"])
    assert not [k for k in parent.data.metrics if k.startswith(("cost/", "auc_pixels/"))], "no cost invented"

    broken = tmp_path / "sweeps" / "older" / "1-coverage-bald_mc-synthetic-s1"
    shutil.copytree(parallel_sweep / "sweeps" / "pair" / broken.name, broken, symlinks=True)
    (broken / "metrics" / "summary.json").write_text('{"auc": {"miou": 0.5}}')  # no "final": copying it fails
    failed = sweep(project_root, tmp_path, "planner=coverage", "seed=1,0", "sweep.name=newest")
    assert failed.returncode != 0
    log = failed.stderr
    assert "job 0-coverage-bald_mc-synthetic-s1 failed with an unexpected error" in log, log[-3000:]
    assert "KeyError: 'final'" in log
    assert log.index("failed with an unexpected error") < log.index("job 1-coverage-bald_mc-synthetic-s0"), (
        "named when it fails, before the next job"
    )


def test_a_job_whose_folder_is_gone_is_restored_from_its_committed_record(project_root, parallel_sweep, tmp_path):
    """The pair's records collected (each with the digest of its job's config); on a machine without the
    sweeps folder, the same jobs are restored from the records in seconds, nothing runs, and collecting the
    restored folders gives the same records back (as a copy for another study)."""
    from omegaconf import OmegaConf

    from ippal.config.results import results_digest
    from ippal.pipeline.jobs import finished_job
    from ippal.pipeline.restore import find_recorded
    from ippal.report.records import collect

    records = tmp_path / "docs" / "studies"
    collect(parallel_sweep / "sweeps" / "pair", records / "pair")
    source = parallel_sweep / "sweeps" / "pair" / "1-coverage-bald_mc-synthetic-s1"
    digest = json.loads((source / "job.json").read_text())["results_digest"]
    assert digest == results_digest(OmegaConf.load(source / "params.yaml"))
    (record,) = [p for p in (records / "pair" / "jobs").glob("coverage-*-s1-*.json")]
    assert json.loads(record.read_text())["results_digest"] == digest
    other = OmegaConf.load(source / "params.yaml")
    other.seed = 7
    assert find_recorded(other, records) is None, "another config finds no record"

    fresh = tmp_path / "machine"
    fresh.mkdir()
    warm = sweep(
        project_root,
        fresh,
        "planner=coverage",
        "seed=1",
        "sweep.name=pair",
        f"sweep.records={records}",
        "sweep.shared_only=true",
    )
    assert warm.returncode == 0, warm.stderr[-3000:]
    assert "it will be restored from the committed record" in warm.stderr, warm.stderr[-3000:]
    assert not list((fresh / "sweeps" / "shared").glob("pretrain-*")), "a job to restore needs no pre-training"
    restored = sweep(project_root, fresh, "planner=coverage", "seed=1", "sweep.name=pair", f"sweep.records={records}")
    assert restored.returncode == 0, restored.stderr[-3000:]
    assert "restored, not run again" in restored.stderr and "mission 0:" not in restored.stderr, "nothing ran"
    job = fresh / "sweeps" / "pair" / "0-coverage-bald_mc-synthetic-s1"
    written = json.loads((job / "job.json").read_text())
    assert written["restored_from"] == str(record) and "reused_from" not in written
    assert finished_job(OmegaConf.load(job / "params.yaml"), job)
    rows = json.loads((source / "metrics" / "evaluation.json").read_text())["iterations"]
    assert json.loads((job / "metrics" / "evaluation.json").read_text())["iterations"] == rows
    again = sweep(project_root, fresh, "planner=coverage", "seed=1", "sweep.name=pair", f"sweep.records={records}")
    assert "finished before with this config" in again.stderr, again.stderr[-3000:]

    for args in (("sweep.name=pair",), ("sweep.name=later", "sweep.records=null")):
        warm = sweep(project_root, fresh, "planner=coverage", "seed=1", *args, "sweep.shared_only=true")
        assert warm.returncode == 0, warm.stderr[-3000:]
        reason = "it finished before" if args == ("sweep.name=pair",) else "it will be copied from the finished job"
        assert reason in warm.stderr, warm.stderr[-3000:]
    assert not list((fresh / "sweeps" / "shared").glob("pretrain-*")), "nothing to run, nothing pre-trained"
    copy = sweep(project_root, fresh, "planner=coverage", "seed=1", "sweep.name=later", "sweep.records=null")
    assert "copied, not run again" in copy.stderr, "the restored folder is a finished job to copy"
    collect(fresh / "sweeps" / "pair", tmp_path / "back")
    (back,) = (tmp_path / "back" / "jobs").glob("*.json")
    original, returned = json.loads(record.read_text()), json.loads(back.read_text())
    returned["job"] = original["job"]  # the folder's number in the other sweep
    assert returned == original, "the record survives the round trip"


def test_each_seed_takes_one_platforms_results_or_runs_here(project_root, parallel_sweep, tmp_path):
    """The pair's records of seed 1, one of them made on another machine (its platform changed): with the
    default sweep.other_platforms=seed the seed runs here (the other machine's job is not restored, the
    other is), and once both are the other machine's the seed takes them; with run a job of another
    platform runs here (and records this machine), with reuse it is restored keeping its platform. A shared
    stage computed on another platform is refused, naming it."""
    from ippal.config.platform import LEGACY, here, key
    from ippal.pipeline.platform_plan import PLAN
    from ippal.report.records import collect

    records = tmp_path / "docs" / "studies"
    collect(parallel_sweep / "sweeps" / "pair", records / "pair")

    def move(pattern: str) -> None:
        (record,) = (records / "pair" / "jobs").glob(pattern)
        data = json.loads(record.read_text())
        assert key(data["platform"]) == here(), "a job run here records this machine"
        record.write_text(json.dumps({**data, "platform": LEGACY}))

    move("coverage-*-s1-*.json")
    fresh = tmp_path / "machine"
    fresh.mkdir()
    both = ("planner=coverage,global_random", "seed=1", "sweep.name=pair", f"sweep.records={records}")
    mixed = sweep(project_root, fresh, *both, "sweep.shared_only=true")
    assert mixed.returncode == 0, mixed.stderr[-3000:]
    assert "seed 1: runs here (1 of its 2 jobs have no results made on this machine" in mixed.stdout, mixed.stdout
    assert json.loads((fresh / "sweeps" / "pair" / PLAN).read_text())["seeds"] == {"1": here()}
    assert "job 0-coverage-bald_mc-synthetic-s1: its shared stages are ready" in mixed.stderr, mixed.stderr[-3000:]
    assert "job 1-global_random-bald_mc-synthetic-s1: it will be restored" in mixed.stderr
    move("global_random-*-s1-*.json")
    legacy = sweep(project_root, fresh, *both, "sweep.shared_only=true")
    assert "seed 1: every job has results made on Intel Xeon" in legacy.stdout, legacy.stdout[-3000:]
    assert json.loads((fresh / "sweeps" / "pair" / PLAN).read_text())["seeds"] == {"1": key(LEGACY)}
    assert legacy.stderr.count("it will be restored from the committed record") == 2

    args = ("planner=coverage", "seed=1", "sweep.name=pair", f"sweep.records={records}")
    restored = sweep(project_root, fresh, *args, "sweep.other_platforms=reuse")
    assert "restored, not run again" in restored.stderr, restored.stderr[-3000:]
    job = fresh / "sweeps" / "pair" / "0-coverage-bald_mc-synthetic-s1"
    assert json.loads((job / "job.json").read_text())["platform"] == LEGACY
    again = sweep(project_root, fresh, *args, "sweep.other_platforms=run")
    assert again.returncode == 0, again.stderr[-3000:]
    assert "not on the platform its seed takes: run here" in again.stderr and "mission 0:" in again.stderr
    assert key(json.loads((job / "job.json").read_text())["platform"]) == here()

    (marker,) = (fresh / "sweeps" / "shared").glob("pretrain-*/complete.json")
    marker.write_text(json.dumps({**json.loads(marker.read_text()), "platform": LEGACY}))
    refused = sweep(
        project_root, fresh, "planner=coverage", "seed=1", "sweep.name=third", "sweep.records=null", "sweep.reuse=false"
    )
    assert refused.returncode != 0 and "this shared stage was computed on Intel Xeon" in refused.stderr
    assert str(marker) in refused.stderr, refused.stderr[-3000:]


def test_stamping_a_record_gives_the_digest_of_its_sweep_job(project_root, parallel_sweep, tmp_path):
    """A record collected before digests were recorded gets, from its study's overrides and its own factors,
    the digest its sweep job has; a record the overrides do not describe is refused, by name."""
    from ippal.core.errors import DataError
    from ippal.pipeline.restore import stamp_records
    from ippal.report.records import collect

    collect(parallel_sweep / "sweeps" / "pair", tmp_path / "pair")
    files = sorted((tmp_path / "pair" / "jobs").glob("*.json"))
    digests = {}
    for path in files:
        data = json.loads(path.read_text())
        digests[path.name] = data.pop("results_digest")
        path.write_text(json.dumps(data))
    assert stamp_records(tmp_path / "pair", ["experiment=tiny"]) == files
    assert {p.name: json.loads(p.read_text())["results_digest"] for p in files} == digests
    assert stamp_records(tmp_path / "pair", ["experiment=tiny"]) == [], "stamped once"

    data = json.loads(files[0].read_text())
    data.pop("results_digest")
    data["config"]["evaluation.inference"] = "ensemble"  # the tiny jobs were tested with MC dropout
    files[0].write_text(json.dumps(data))
    with pytest.raises(DataError, match=r"evaluation.inference is 'ensemble', the composed job's 'mc_dropout'"):
        stamp_records(tmp_path / "pair", ["experiment=tiny"])


def test_keep_maps_false_deletes_a_finished_jobs_maps_and_nothing_else(project_root, parallel_sweep):
    """A copy made with sweep.keep_maps=false loses its missions' .npy maps; its source (hard links) keeps them."""
    source = parallel_sweep / "sweeps" / "pair" / "2-global_random-bald_mc-synthetic-s0"
    overrides = (
        "planner=global_random",
        "seed=0",
        "sweep.name=slim",
        "tracking.enabled=false",
        "sweep.keep_maps=false",
    )
    result = sweep(project_root, parallel_sweep, *overrides)
    assert result.returncode == 0, result.stderr[-3000:]
    copy = parallel_sweep / "sweeps" / "slim" / "0-global_random-bald_mc-synthetic-s0"
    assert "terrain maps deleted" in result.stderr and "sweep.keep_maps=false" in result.stderr
    assert not list(copy.glob("data/missions/mission_*/maps")), "the copy's maps are gone"
    assert len(list(source.glob("data/missions/mission_*/maps/logodds.npy"))) == 2, "the source keeps its own"
    for kept in ("metrics/evaluation.json", "data/missions/mission_01/path.json", "data/models/model_02/model.pt"):
        assert (copy / kept).read_bytes() == (source / kept).read_bytes(), kept
    again = sweep(project_root, parallel_sweep, *overrides)  # finished before: nothing left to delete, no error
    assert again.returncode == 0 and "finished before with this config" in again.stderr
    assert "terrain maps deleted" not in again.stderr


def test_shared_only_computes_the_shared_stages_and_no_job(project_root, parallel_sweep):
    """sweep.shared_only=true (run before a parallel sweep): a new pre-training is computed in the shared folder,
    the job itself is not run; the job run afterwards reuses it."""
    shared = parallel_sweep / "sweeps" / "shared"
    before = set(shared.glob("pretrain-*"))
    overrides = ("planner=coverage", "seed=0", "pretrain.seed=9", "sweep.name=warm", "tracking.enabled=false")
    warm = sweep(project_root, parallel_sweep, *overrides, "sweep.shared_only=true")
    assert warm.returncode == 0, warm.stderr[-3000:]
    assert "its shared stages are ready" in warm.stderr and "[pretrain] computed in" in warm.stderr
    new = set(shared.glob("pretrain-*")) - before
    assert len(new) == 1 and (new.pop() / "complete.json").is_file()
    job = parallel_sweep / "sweeps" / "warm" / "0-coverage-bald_mc-synthetic-s0"
    assert not (job / "params.yaml").exists() and not (job / "data").exists(), "the job itself did not run"
    assert not list(shared.glob(".shared-only-*")), "the scratch folder is gone"
    run = sweep(project_root, parallel_sweep, *overrides)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "[pretrain] reused from" in run.stderr and "[pretrain] computed in" not in run.stderr
    assert (job / "job.json").is_file()


def test_every_job_appears_once_in_mlflow_with_its_children(parallel_sweep):
    client = MlflowClient(f"sqlite:///{parallel_sweep / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("pair")
    runs = client.search_runs([experiment.experiment_id])
    parents = [r for r in runs if r.data.tags.get("ippal.step") == "experiment"]
    assert sorted((r.data.tags["planner"], r.data.tags["seed"]) for r in parents) == [
        ("coverage", "0"),
        ("coverage", "1"),
        ("global_random", "0"),
        ("global_random", "1"),
    ]
    for parent in parents:
        children = {
            r.data.tags["ippal.step"] for r in runs if r.data.tags.get("mlflow.parentRunId") == parent.info.run_id
        }
        assert {"mission@0", "label@0", "retrain@0", "mission@1", "label@1", "retrain@1", "evaluate"} <= children
        assert parent.data.tags["git_commit"] and parent.data.tags["dataset"] == "synthetic"
        assert parent.info.status == "FINISHED", "each job ends its parent run"
        assert "final/miou" in parent.data.metrics
    assert experiment.tags["mlflow.experimentKind"] == "custom_model_development"
    assert sum(r.data.tags.get("ippal.step") == "pretrain" for r in runs) == 1
    assert [r for r in runs if r.data.tags.get("ippal.step") == "report"], "the report is logged"


@pytest.mark.slow
def test_parallel_jobs_through_a_local_tracking_server(project_root, tmp_path):
    result = sweep(
        project_root,
        tmp_path,
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        "planner=coverage,global_random",
        "seed=0",
        "sweep.name=srv",
        "sweep.tracking=server",
        "sweep.port=5079",
    )
    assert result.returncode == 0, result.stderr[-4000:]
    client = MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("srv").experiment_id])
    parents = [r for r in runs if r.data.tags.get("ippal.step") == "experiment"]
    assert len(parents) == 2
    for parent in parents:
        assert sum(r.data.tags.get("mlflow.parentRunId") == parent.info.run_id for r in runs) >= 7
        # Artifacts went through the server (mlflow-artifacts:/ URIs) into its artifact destination.
        stored = list(tmp_path.glob(f"mlartifacts/**/{parent.info.run_id}/artifacts/results/active_learning.png"))
        assert len(stored) == 1


def test_submitit_local_launcher(project_root, parallel_sweep):
    """A job run through submitit (beside the pair's sweep: its shared stages are reused; sweep.reuse=false, so
    the pair's finished copy of the job is not taken and the launcher runs it)."""
    result = sweep(
        project_root,
        parallel_sweep,
        "hydra/launcher=submitit_local",
        "planner=coverage",
        "seed=1",
        "sweep.name=sub",
        "sweep.reuse=false",
        "tracking.enabled=false",
    )
    assert result.returncode == 0, result.stderr[-4000:]
    job = parallel_sweep / "sweeps" / "sub" / "0-coverage-bald_mc-synthetic-s1"
    assert (job / "metrics" / "summary.json").exists()
    assert "reused_from" not in json.loads((job / "job.json").read_text()), "run, not copied"


def _fake_job(folder: Path, planner: str, seed: int, curve: list[tuple[int, float]]) -> None:
    (folder / "metrics").mkdir(parents=True)
    (folder / "params.yaml").write_text(
        f"planner: {{name: {planner}}}\nacquisition: {{name: bald_mc}}\ndataset: {{name: synthetic}}\nseed: {seed}\n"
    )
    rows = [
        {"iteration": k, "labelled_images": x, "miou": y, "accuracy": y, "f1": y, "ece": 0.1}
        for k, (x, y) in enumerate(curve)
    ]
    (folder / "metrics" / "evaluation.json").write_text(json.dumps({"iterations": rows}))
    (folder / "metrics" / "summary.json").write_text("{}")
    (folder / "job.json").write_text(json.dumps({"seconds": {"mission@0": 60.0}}))


def test_report_images_to_reach_coverage(tmp_path):
    _fake_job(tmp_path / "a", "coverage", 0, [(0, 0.3), (50, 0.4), (100, 0.5)])
    _fake_job(tmp_path / "b", "coverage", 1, [(0, 0.3), (50, 0.45), (100, 0.5)])
    _fake_job(tmp_path / "c", "cmaes", 0, [(0, 0.3), (40, 0.5), (80, 0.6)])
    _fake_job(tmp_path / "d", "cmaes", 1, [(0, 0.3), (40, 0.4), (80, 0.6)])
    (tmp_path / "e" / "metrics").mkdir(parents=True)  # a job without results: left out
    write_report(tmp_path)
    summary = json.loads((tmp_path / "report.json").read_text())
    cmaes = summary["groups"]["cmaes / bald_mc"]
    assert cmaes["to_reach"]["target_miou"] == pytest.approx(0.5)
    # seed 0 reaches 0.5 at its measured 40 images, seed 1 first at 80 (not interpolated)
    assert cmaes["to_reach"]["mean_images"] == pytest.approx(60.0)
    assert summary["groups"]["coverage / bald_mc"]["final_miou"]["mean"] == pytest.approx(0.5)
    assert summary["common_range"] == [0.0, 80.0]
    assert "| cmaes / bald_mc | 2 |" in (tmp_path / "report.md").read_text()
    assert "(4 jobs)" in (tmp_path / "report.md").read_text()
    assert summarise([])["groups"] == {}


def test_sweep_callback_pickles_without_its_server_handle():
    """joblib pickles Hydra's callbacks into its workers; a running server's handle must not go along."""
    import pickle
    import threading

    from ippal.sweep import SweepCallback

    callback = SweepCallback(tracking="server", port=5080)
    callback.server = threading.Lock()  # stands for the Popen handle: not picklable
    copy = pickle.loads(pickle.dumps(callback))
    assert copy.server is None and copy.tracking == "server" and copy.port == 5080
    assert callback.server is not None


def test_an_unreachable_tracking_server_stops_the_sweep_before_any_job(project_root, tmp_path):
    import socket
    import time

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    started = time.monotonic()
    result = sweep(project_root, tmp_path, "planner=coverage", "seed=0", f"tracking.uri=http://127.0.0.1:{port}")
    assert result.returncode != 0
    assert f"'tracking.uri' = 'http://127.0.0.1:{port}'" in result.stderr, result.stderr[-3000:]
    assert not list(tmp_path.glob("sweeps/study/*/data")), "no job ran"
    assert time.monotonic() - started < 120  # not minutes of retries per request


def test_server_mode_refuses_a_busy_port(project_root, tmp_path):
    """A server left by an interrupted sweep must not silently receive the new sweep's runs."""
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        result = sweep(
            project_root, tmp_path, "planner=coverage", "seed=0", "sweep.tracking=server", f"sweep.port={port}"
        )
    assert result.returncode != 0
    assert f"sweep.port={port}" in result.stderr and "already in use" in result.stderr


def test_the_slurm_launcher_submits_the_settings_a_user_changes(project_root, tmp_path):
    """``hydra/launcher=slurm`` up to the ``sbatch`` call (there is no Slurm here): a stand-in ``sbatch``
    keeps the script submitit wrote and refuses the job; the script carries the documented overrides.
    (submitit looks for ``srun`` first: a stand-in that fails if called.)"""
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    bin_dir, script = tmp_path / "bin", tmp_path / "submitted.sh"
    bin_dir.mkdir()
    (bin_dir / "sbatch").write_text(f'#!/bin/sh\ncp "$1" {script}\necho "sbatch: error: no Slurm here" >&2\nexit 1\n')
    (bin_dir / "srun").write_text("#!/bin/sh\nexit 1\n")
    for tool in ("sbatch", "srun"):
        (bin_dir / tool).chmod(0o755)
    env = sweep_env(project_root, PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    result = subprocess.run(
        sweep_command(
            "hydra/launcher=slurm",
            "hydra.launcher.partition=gpu",
            "hydra.launcher.account=proj",
            "hydra.launcher.qos=normal",
            "+hydra.launcher.additional_parameters.mail_type=END",
            "hydra.launcher.timeout_min=90",
            "hydra.launcher.cpus_per_task=4",
            "hydra.launcher.gpus_per_node=0",
            "hydra.launcher.mem_gb=16",
            "hydra.launcher.array_parallelism=2",
            "hydra.launcher.setup=[source /opt/venv/bin/activate]",
            "planner=coverage,global_random",
            "seed=0,1,2",
            "tracking.enabled=false",
        ),
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode != 0 and "no Slurm here" in result.stderr, result.stderr[-3000:]
    sbatch = script.read_text()
    for line in (
        "#SBATCH --partition=gpu",
        "#SBATCH --account=proj",
        "#SBATCH --qos=normal",
        "#SBATCH --mail-type=END",
        "#SBATCH --time=90",
        "#SBATCH --cpus-per-task=4",
        "#SBATCH --gpus-per-node=0",
        "#SBATCH --mem=16GB",
        "#SBATCH --array=0-5%2",  # 6 jobs, 2 at a time
        "source /opt/venv/bin/activate",
    ):
        assert line in sbatch.splitlines(), (line, sbatch)
    # Every job's folder and submitit's files under the folder the sweep was started from.
    assert f"#SBATCH --output={tmp_path}/sweeps/study/.submitit/%A_%a/%A_%a_0_log.out" in sbatch.splitlines()
    assert not list(tmp_path.glob("sweeps/study/*/data")), "no job ran"


def test_exclude_entries_match_every_key_of_one_entry():
    from omegaconf import OmegaConf

    from ippal.core.errors import ConfigError
    from ippal.sweep import excluded_by
    from tests.conftest import compose_params

    params = compose_params(["planner=coverage", "acquisition=entropy", "seed=2"])
    exclude = OmegaConf.create(
        [
            {"planner.name": "cmaes"},  # another planner
            {"planner.name": "coverage", "acquisition.name": ["bald_mc", "novelty"]},  # another acquisition
            {"planner.name": ["mcts", "coverage"], "acquisition.name": ["novelty", "entropy"], "seed": [2, 3]},
        ]
    )
    assert excluded_by(params, exclude) == 2
    assert excluded_by(params, exclude[:2]) is None
    assert excluded_by(params, []) is None
    assert excluded_by(params, OmegaConf.create([{"mission.start": "top_left", "seed": 2.0}])) == 0
    with pytest.raises(ConfigError, match=r"sweep\.exclude\[0\]\.planner\.nmae"):
        excluded_by(params, OmegaConf.create([{"planner.nmae": "coverage"}]))


def test_excluded_jobs_do_not_run(project_root, tmp_path):
    result = sweep(
        project_root,
        tmp_path,
        "planner=coverage",
        "acquisition=bald_mc,entropy",
        "seed=0",
        "tracking.enabled=false",
        "sweep.exclude=[{planner.name: coverage}]",
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stderr.count("is excluded by sweep.exclude[0]: not run") == 2, result.stderr[-3000:]
    assert not list(tmp_path.glob("sweeps/study/*/data")) and not list(tmp_path.glob("sweeps/study/*/params.yaml"))


def test_progress_finds_the_waiting_jobs_a_sweep_will_copy(project_root, parallel_sweep, monkeypatch):
    """A study not started yet whose grid holds three of the pair's jobs and one new one."""
    import yaml

    from ippal.report import progress

    study = parallel_sweep / "sweeps" / "later"
    study.mkdir()
    multirun = {
        "hydra": {
            "sweeper": {"params": {"planner": "coverage,global_random", "seed": "0,5"}},
            "overrides": {"task": ["experiment=tiny"]},
        },
        "sweep": {"name": "later", "exclude": [{"planner.name": "global_random", "seed": [5]}]},
    }
    (study / "multirun.yaml").write_text(yaml.safe_dump(multirun))
    monkeypatch.chdir(project_root)
    found = progress.study_progress(study, copies=True)
    assert (found.jobs, found.excluded, found.to_copy, found.to_run) == (4, 1, 2, 1)  # coverage s5 is new
    assert progress.study_progress(study).to_copy is None and progress.study_progress(study).to_run == 3
