"""scripts/run_studies.sh: the study queue's order, worlds and launchers (run with a stub ``python`` that
prints its arguments, so nothing is computed)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest
import yaml

from tests.conftest import PROJECT_ROOT

SCRIPT = PROJECT_ROOT / "scripts" / "run_studies.sh"
JOBLIB = "hydra/launcher=joblib"


def queue(tmp_path: Path, *args: str, jobs: str | None = None) -> subprocess.CompletedProcess:
    stub = tmp_path / "bin"
    stub.mkdir(exist_ok=True)
    (stub / "python").write_text('#!/bin/sh\necho "python $*"\n')
    (stub / "python").chmod(0o755)
    env = {**os.environ, "PATH": f"{stub}:{os.environ['PATH']}"}
    env.pop("IPPAL_STUDY_JOBS", None)
    if jobs is not None:
        env["IPPAL_STUDY_JOBS"] = jobs
    return subprocess.run(["bash", str(SCRIPT), *args], capture_output=True, text=True, env=env, check=False)


def sweeps(out: str, shared_only: bool = False) -> list[str]:
    """The sweep command lines (without the shared-only passes, or only those)."""
    lines = [line.removeprefix("python -m ippal.sweep -m ") for line in out.splitlines() if "ippal.sweep" in line]
    return [line for line in lines if ("sweep.shared_only=true" in line) == shared_only]


def seeds_of(line: str) -> set[int]:
    """The seeds a sweep command line runs: its ``seed=`` override, else its preset's sweeper list."""
    words = line.split()
    for word in words:
        if word.startswith("seed="):
            return {int(s) for s in word.removeprefix("seed=").split(",")}
    preset = words[0].removeprefix("experiment=")
    config = yaml.safe_load((PROJECT_ROOT / "conf" / "experiment" / f"{preset}.yaml").read_text())
    return {int(s) for s in str(config["hydra"]["sweeper"]["params"]["seed"]).split(",")}


def test_the_decisive_studies_come_first_and_every_claim_gets_both_worlds(tmp_path):
    run = sweeps(queue(tmp_path).stdout)
    presets = [
        line.split()[0].removeprefix("experiment=") + (" dubai" if "dataset=dubai" in line else "") for line in run
    ]
    assert presets[:6] == [
        "study_planners_core",
        "study_acquisition",
        "study_labelling",
        "study_planners_core dubai",
        "study_acquisition dubai",
        "study_labelling dubai",
    ]
    assert sum(p.startswith("study_labelling") for p in presets) == 2, "one grid per world, in one sweep each"
    assert "study_acquisition" in run[1] and "seed=0,1,2" in run[1]  # the acquisition grid's seeds 0-2 first
    for study in ("study_planners", "study_mapping", "study_labelling"):  # C1-C4 and issue 13 on both worlds
        assert f"{study} dubai" in presets and study in presets
    assert presets[-2:] == ["study_robustness", "study_robustness dubai"], "the robustness axes last, both worlds"
    synthetic = [line for line in run if "dataset=dubai" not in line]
    acquisition = [line for line in synthetic if line.startswith("experiment=study_acquisition")]
    planners = [line for line in synthetic if line.startswith("experiment=study_planners ")]
    assert [a.split()[1] for a in acquisition] == ["seed=0,1,2", "seed=3,4"]  # every seed, each once
    assert [p.split()[1] for p in planners] == ["seed=0,1,2", "seed=3,4"]
    assert run.index(acquisition[1]) < run.index(planners[1]), "planners' seeds 3-4 copy acquisition's"
    for study in ("study_mapping", "study_robustness"):  # they copy the planner study's seeds 3-4
        (line,) = [line for line in synthetic if line.startswith(f"experiment={study} ")]
        assert seeds_of(line) == {3, 4, 5} and run.index(planners[1]) < run.index(line)
        assert seeds_of(line.split()[0]) == {3, 4, 5}, f"{study}'s preset runs the seeds the queue runs"
    for line in run:
        if "dataset=dubai" in line:
            name = line.split()[0].removeprefix("experiment=").removesuffix("_core")
            assert f"sweep.name={name}_dubai" in line and "seed=0,1,2" in line


def test_rows_finished_one_at_a_time_keep_their_launcher_and_the_others_run_two_at_a_time(tmp_path):
    run = sweeps(queue(tmp_path).stdout)
    for line in run:  # jobs of one seed that a comparison pairs run with one launcher
        # the synthetic seeds 0-2 of the acquisition grid ran one at a time (and are only restored); the
        # planner study's part 1 did too, but it runs again on this CPU in its whole grid, two at a time
        finished_serial = line.startswith("experiment=study_acquisition")
        serial = "dataset=dubai" not in line and finished_serial and bool(seeds_of(line) & {0, 1, 2})
        assert (JOBLIB not in line) == serial, line
        if not serial:
            assert "hydra.launcher.n_jobs=2" in line
    out = queue(tmp_path).stdout.splitlines()
    for k, line in enumerate(out):  # each parallel sweep right after its shared stages' serial pass
        if JOBLIB in line:
            warm = out[k - 1]
            assert warm.endswith("sweep.shared_only=true") and JOBLIB not in warm
            assert warm.removesuffix(" sweep.shared_only=true") == line.split(f" {JOBLIB}")[0]
    assert len(sweeps(queue(tmp_path).stdout, shared_only=True)) == sum(JOBLIB in line for line in run)
    assert all(JOBLIB not in line for line in sweeps(queue(tmp_path, jobs="1").stdout))  # all one at a time
    assert not sweeps(queue(tmp_path, jobs="1").stdout, shared_only=True)
    assert all("n_jobs=3" in line for line in sweeps(queue(tmp_path, "dubai", jobs="3").stdout))


@pytest.mark.parametrize("jobs", ["0", "two", "-1"])
def test_a_bad_job_count_stops_before_any_sweep(tmp_path, jobs):
    result = queue(tmp_path, jobs=jobs)
    assert result.returncode == 2 and f"IPPAL_STUDY_JOBS={jobs}: expected a whole number >= 1" in result.stderr
    assert not sweeps(result.stdout)
