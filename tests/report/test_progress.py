"""Study progress from the sweep folders: the grid as Hydra launches it, each point's state, the time left."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import yaml

from ippal.config.platform import LEGACY, fingerprint, key
from ippal.core.errors import DataError
from ippal.report.progress import grid, jobs_at_once, main, study_progress

MULTIRUN = {
    "hydra": {
        "sweeper": {"params": {"seed": "0,1", "planner": "coverage,cmaes"}},
        "overrides": {"task": ["experiment=study_x", "acquisition=bald_mc,random", "seed=0,1,2"]},
    },
    "sweep": {"name": "study_x", "exclude": [{"planner.name": "coverage", "acquisition.name": ["random"]}]},
}


def job(study: Path, n: int, point: dict, seconds: float | None = None, reused: str | None = None) -> Path:
    folder = study / f"{n}-{point['planner']}-{point['acquisition']}-s{point['seed']}"
    (folder / ".hydra").mkdir(parents=True)
    overrides = [f"{k}={v}" for k, v in point.items()]
    (folder / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides[::-1]))  # order does not matter
    if seconds is not None:
        record = {"seconds": {"mission@0": seconds / 2, "retrain@0": seconds / 2}, "platform": fingerprint()}
        if reused:
            record["reused_from"] = reused
        (folder / "job.json").write_text(json.dumps(record))
    return folder


def test_the_grid_is_hydras_launch_order():
    points = grid(MULTIRUN)
    assert len(points) == 3 * 2 * 2  # seed=0,1,2 from the command line replaces the preset's 0,1 in its place
    assert list(points[0]) == ["seed", "planner", "experiment", "acquisition"]
    assert [(p["seed"], p["planner"], p["acquisition"]) for p in points[:4]] == [
        ("0", "coverage", "bald_mc"),
        ("0", "coverage", "random"),
        ("0", "cmaes", "bald_mc"),
        ("0", "cmaes", "random"),
    ]
    assert {p["experiment"] for p in points} == {"study_x"}


def test_states_and_the_time_left_per_group(tmp_path, caplog):
    study = tmp_path / "sweeps" / "study_x"
    study.mkdir(parents=True)
    (study / "multirun.yaml").write_text(yaml.safe_dump(MULTIRUN))
    points = grid(MULTIRUN)
    job(study, 0, points[0], seconds=600)  # coverage bald_mc s0
    job(study, 1, points[1])  # excluded (coverage random): its folder has no job.json, and never will
    job(study, 2, points[2], seconds=300)  # cmaes bald_mc s0
    job(study, 3, points[3], seconds=900, reused="study_y/3-cmaes-random-s0")  # copied: not timed here
    job(study, 4, points[4])  # coverage bald_mc s1: started, not finished
    progress = study_progress(study)
    assert (progress.jobs, progress.excluded, progress.finished, progress.copied) == (12, 3, 3, 1)
    assert (progress.unfinished, progress.to_run, progress.unknown) == (1, 5, 0)
    # waiting: coverage/bald_mc s1, s2 (600 s each), cmaes/bald_mc s1, s2 (300 s), cmaes/random s1, s2 (no
    # timed job of its own group: the median of all timed jobs, 450 s)
    assert progress.seconds_left == pytest.approx(2 * 600 + 2 * 300 + 2 * 450)
    with caplog.at_level("INFO", logger="ippal.report.progress"):
        main([str(tmp_path / "sweeps")])
    assert "| study_x | 12 | 3 | 3 (1) | 1 | 5 | 7.5 | 1 | 0.8 |" in caplog.text
    # the same sweep run two jobs at a time (hydra/launcher=joblib hydra.launcher.n_jobs=2): half the time
    parallel = {**MULTIRUN, "hydra": {**MULTIRUN["hydra"], "launcher": {"_target_": JOBLIB, "n_jobs": 2}}}
    (study / "multirun.yaml").write_text(yaml.safe_dump(parallel))
    assert study_progress(study).seconds_left == pytest.approx((2 * 600 + 2 * 300 + 2 * 450) / 2)


def test_a_folder_last_visited_by_the_shared_stage_pass_is_still_its_grid_point(tmp_path):
    """run_studies.sh's shared-stage pass rewrites every job folder's overrides.yaml with
    sweep.shared_only=True; until the sweep reaches the job again, the folder (finished or not) is found."""
    study = tmp_path / "sweeps" / "study_x"
    study.mkdir(parents=True)
    (study / "multirun.yaml").write_text(yaml.safe_dump(MULTIRUN))
    points = grid(MULTIRUN)
    folder = job(study, 0, points[0], seconds=600)
    overrides = folder / ".hydra" / "overrides.yaml"
    overrides.write_text(yaml.safe_dump([*yaml.safe_load(overrides.read_text()), "sweep.shared_only=True"]))
    progress = study_progress(study)
    assert (progress.finished, progress.seconds) == (1, [600.0])


def test_a_job_finished_on_another_platform_waits_unless_the_sweep_reuses_it(tmp_path):
    """sweep.other_platforms=run (the default) runs it here again, so it is counted as unfinished; reuse
    takes it."""
    study = tmp_path / "sweeps" / "study_x"
    study.mkdir(parents=True)
    (study / "multirun.yaml").write_text(yaml.safe_dump(MULTIRUN))
    points = grid(MULTIRUN)
    job(study, 0, points[0], seconds=600)
    elsewhere = job(study, 2, points[2], seconds=300)
    record = json.loads((elsewhere / "job.json").read_text())
    (elsewhere / "job.json").write_text(json.dumps({**record, "platform": LEGACY}))
    progress = study_progress(study)
    assert (progress.finished, progress.unfinished, progress.seconds) == (1, 1, [600.0])
    (study / "platform_plan.json").write_text(json.dumps({"seeds": {"0": key(LEGACY)}}))  # seed 0 takes it
    taking = study_progress(study)
    assert (taking.finished, taking.unfinished, taking.seconds) == (1, 1, [300.0]), "and this machine's waits"
    (study / "platform_plan.json").unlink()
    reusing = {**MULTIRUN, "sweep": {**MULTIRUN["sweep"], "other_platforms": "reuse"}}
    (study / "multirun.yaml").write_text(yaml.safe_dump(reusing))
    assert study_progress(study).finished == 2


JOBLIB = "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher"


def test_a_boolean_grid_finds_the_folders_hydra_wrote_with_capitals(tmp_path):
    """Hydra parses ``labelling.pseudo_labels.enabled: false,true`` and writes ``...enabled=False`` into the job's
    overrides.yaml: the folder is still the grid point's."""
    study = tmp_path / "sweeps" / "study_b"
    study.mkdir(parents=True)
    multirun = {"hydra": {"sweeper": {"params": {"seed": "0", "labelling.pseudo_labels.enabled": "false,true"}}}}
    (study / "multirun.yaml").write_text(yaml.safe_dump(multirun))
    for n, flag in enumerate(("False", "True")):
        folder = study / f"{n}-job"
        (folder / ".hydra").mkdir(parents=True)
        (folder / ".hydra" / "overrides.yaml").write_text(
            yaml.safe_dump(["seed=0", f"labelling.pseudo_labels.enabled={flag}"])
        )
    (study / "0-job" / "job.json").write_text(json.dumps({"seconds": {"mission@0": 60.0}, "platform": fingerprint()}))
    progress = study_progress(study)
    assert (progress.jobs, progress.finished, progress.unfinished, progress.to_run) == (2, 1, 1, 0)


def test_jobs_at_once_follow_the_launcher():
    assert jobs_at_once({"hydra": {"launcher": {"_target_": "hydra._internal.core_plugins.basic_launcher"}}}) == 1
    assert jobs_at_once({}) == 1
    assert jobs_at_once({"hydra": {"launcher": {"_target_": JOBLIB, "n_jobs": 3}}}) == 3
    assert jobs_at_once({"hydra": {"launcher": {"_target_": JOBLIB, "n_jobs": -1}}}) == os.cpu_count()
    assert jobs_at_once({"hydra": {"launcher": {"_target_": JOBLIB, "n_jobs": None}}}) == 1


def test_a_folder_without_studies_is_a_clear_error(tmp_path, caplog):
    with pytest.raises(SystemExit) as stop:
        main([str(tmp_path)])
    assert stop.value.code == 2 and "holds no study folder" in caplog.text
    with pytest.raises(DataError, match="multirun.yaml: not found"):
        study_progress(tmp_path)


def test_a_malformed_multirun_file_names_itself(tmp_path, caplog):
    study = tmp_path / "study_x"
    study.mkdir()
    (study / "multirun.yaml").write_text("hydra: [unclosed\n")
    with pytest.raises(DataError, match=r"study_x/multirun.yaml: not valid YAML"):
        study_progress(study)
    with pytest.raises(SystemExit) as stop:
        main([str(tmp_path)])
    assert stop.value.code == 2 and "multirun.yaml: not valid YAML" in caplog.text
