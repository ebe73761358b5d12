"""DVC's Hydra integration: `dvc exp run -S ...` composes conf/; a queued grid runs and is listed."""

from __future__ import annotations

import json
import time

import pytest

from tests.integration.test_chain import TINY_CHAIN, dvc, make_project


@pytest.mark.slow
def test_queued_grid_of_two_experiments(project_root, tmp_path, monkeypatch):
    project = make_project(project_root, tmp_path / "p", TINY_CHAIN)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{project / 'mlflow.db'}")
    queued = dvc(["exp", "run", "--queue", "-S", "experiment=tiny", "-S", "planner=coverage,global_random"], project)
    assert queued.returncode == 0, queued.stderr
    assert queued.stdout.count("Queued experiment") == 2, queued.stdout
    started = dvc(["queue", "start", "-j", "1"], project)
    assert started.returncode == 0, started.stderr
    deadline = time.time() + 900
    while time.time() < deadline:
        status = dvc(["queue", "status"], project).stdout
        if "Queued" not in status and "Running" not in status:
            break
        time.sleep(5)
    assert status.count("Success") == 2, status
    shown = json.loads(dvc(["exp", "show", "--json"], project).stdout)
    experiments = [e for rev in shown for e in (rev.get("experiments") or [])]
    assert len(experiments) == 2
    summaries = []
    for exp in experiments:
        data = exp["revs"][0]["data"]
        assert data["params"]["params.yaml"]["data"]["num_missions"] == 2
        summaries.append(data["metrics"]["metrics/summary.json"]["data"])
    planners = {e["revs"][0]["data"]["params"]["params.yaml"]["data"]["planner"]["name"] for e in experiments}
    assert planners == {"coverage", "global_random"}
    # Both share the dataset and the pre-trained model (same seeds): identical model-0 figures; the
    # planners fly different paths, so each experiment's results are its own, not a copy of the other's.
    assert summaries[0]["pretrained"] == summaries[1]["pretrained"]
    assert all(s["labelled_images"] >= 2 for s in summaries)
    assert (summaries[0]["labelled_images"], summaries[0]["final"]) != (
        summaries[1]["labelled_images"],
        summaries[1]["final"],
    )
