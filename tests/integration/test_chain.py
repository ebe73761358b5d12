"""The whole chain through DVC on a tiny config (about a minute), and its reproducibility."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf

from ippal.config.compose import to_yaml
from ippal.pipeline.chain import run_chain
from tests.conftest import TINY_DATASET, TINY_TRAINING, compose_params
from tests.integration.chain_checks import assert_chain_consistent

TINY_CHAIN = [*TINY_DATASET, *TINY_TRAINING, "num_missions=2", "mission.budget_s=120", "tracking.experiment=it"]


def env(project: Path | None = None) -> dict[str, str]:
    """The environment for git/dvc in a scratch ``project``: its stages import the project's own src/."""
    e = dict(os.environ)
    e["PATH"] = str(Path(sys.executable).parent) + os.pathsep + e.get("PATH", "")
    if project is not None:  # not the checkout the tests run from (PYTHONPATH) or the venv's install
        e["PYTHONPATH"] = str(Path(project).resolve() / "src")
    e.update(MLFLOW_DISABLE_TELEMETRY="true", DO_NOT_TRACK="true", DVC_NO_ANALYTICS="1")
    e.pop("IPPAL_ROOT", None)
    return e


def make_project(project_root: Path, target: Path, overrides: list[str]) -> Path:
    """A fresh git repository holding the project's tracked files and a params.yaml for ``overrides``."""
    files = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard"], cwd=project_root, check=True, capture_output=True, text=True
    ).stdout.split()
    for name in files:
        src = project_root / name
        if src.is_file() and not name.startswith(("data/", "metrics/", "plots/")):
            dst = target / name
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
    for stale in ("dvc.lock",):
        (target / stale).unlink(missing_ok=True)
    params = compose_params([*overrides, f"tracking.uri=sqlite:///{target / 'mlflow.db'}"])
    (target / "params.yaml").write_text(to_yaml(params))
    for cmd in (
        ["git", "init", "-q"],
        ["git", "add", "-A"],
        ["git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "init"],
    ):
        subprocess.run(cmd, cwd=target, check=True, env=env())
    return target


def dvc(args: list[str], cwd: Path, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(Path(sys.executable).parent / "dvc"), *args], cwd=cwd, env=env(cwd), text=True, capture_output=True, **kw
    )


@pytest.fixture(scope="module")
def project(project_root, tmp_path_factory):
    target = make_project(project_root, tmp_path_factory.mktemp("project"), TINY_CHAIN)
    result = dvc(["repro"], target)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return target


def test_repro_produces_metrics_and_plots(project):
    # The labelled sets, the curve's rows and every model's metrics agree with a recomputation.
    assert_chain_consistent(project, OmegaConf.load(project / "params.yaml"))
    shown = dvc(["metrics", "show", "--json"], project)
    assert shown.returncode == 0 and "miou" in shown.stdout
    plots = dvc(["plots", "show", "-o", str(project / "plots_html")], project)
    assert plots.returncode == 0, plots.stderr
    html = (project / "plots_html" / "index.html").read_text()
    assert "active_learning.png" in html and "path.png" in html
    assert dvc(["status"], project).stdout.strip().endswith("up to date.")


def test_mlflow_has_one_parent_with_a_child_per_step(project):
    client = MlflowClient(f"sqlite:///{project / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("it").experiment_id])
    parents = [r for r in runs if r.data.tags.get("ippal.step") == "experiment"]
    assert len(parents) == 1
    children = {
        r.data.tags["ippal.step"] for r in runs if r.data.tags.get("mlflow.parentRunId") == parents[0].info.run_id
    }
    assert children == {
        "pretrain",
        "mission@0",
        "label@0",
        "retrain@0",
        "mission@1",
        "label@1",
        "retrain@1",
        "evaluate",
    }
    parent = parents[0]
    assert len(client.get_metric_history(parent.info.run_id, "test/miou")) == 3
    artifacts = {a.path for a in client.list_artifacts(parent.info.run_id, "results")}
    assert "results/active_learning.png" in artifacts


def test_in_process_chain_reproduces_the_dvc_run(project, tmp_path):
    """Same seed and config: identical poses and metrics, whether run by DVC or in-process."""
    params = compose_params([*TINY_CHAIN, "tracking.enabled=false"])
    run_chain(params, tmp_path, log=lambda _: None)
    for rel in ("data/missions/mission_01/path.json", "metrics/evaluation.json"):
        assert (tmp_path / rel).read_text() == (project / rel).read_text(), rel


@pytest.mark.slow
def test_killed_repro_resumes_to_the_same_result(project_root, project, tmp_path):
    """Kill `dvc repro` while a stage runs, run it again: the results equal an uninterrupted run."""
    target = make_project(project_root, tmp_path / "p", TINY_CHAIN)
    proc = subprocess.Popen(
        [str(Path(sys.executable).parent / "dvc"), "repro"],
        cwd=target,
        env=env(target),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.time() + 300
    while not (target / "data/labelled/labelled_00").exists() and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(2.0)  # now inside retrain@0
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    result = dvc(["repro"], target)
    assert result.returncode == 0, result.stderr[-2000:]
    for rel in ("data/missions/mission_01/path.json", "metrics/evaluation.json"):
        assert (target / rel).read_text() == (project / rel).read_text(), rel
