"""The whole chain through DVC on a tiny config (about a minute), and its reproducibility."""

from __future__ import annotations

import json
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


def test_repro_produces_metrics_and_plots(project):
    # The labelled sets, the curve's rows and every model's metrics agree with a recomputation.
    assert_chain_consistent(project, OmegaConf.load(project / "params.yaml"))
    shown = dvc(["metrics", "show", "--json"], project)
    assert shown.returncode == 0 and "miou" in shown.stdout and '"test_auroc"' in shown.stdout
    plots = dvc(["plots", "show", "-o", str(project / "plots_html")], project)
    assert plots.returncode == 0, plots.stderr
    html = (project / "plots_html" / "index.html").read_text()
    assert "active_learning.png" in html and "per_class_iou.png" in html and "path.png" in html
    assert dvc(["status"], project).stdout.strip().endswith("up to date.")


def test_plots_render_offline(project, tmp_path):
    """`dvc plots show` draws images only: no script from a CDN, every picture shows without network."""
    import html as html_lib
    import re

    from tests.integration.browser import dump_dom

    out = tmp_path / "plots_html"
    assert dvc(["plots", "show", "-o", str(out)], project).returncode == 0
    page = (out / "index.html").read_text()
    assert not re.search(r"<script[^>]+src=[\"']?(https?:)?//", page), "a script from the network"
    assert not re.findall(r"(?:src|href)=[\"']?(https?://[^\"' >]+)", page)
    # Render it with every host name unresolvable; record which images decoded and what the page loaded.
    probe = page.replace(
        "</body>",
        "<script>window.addEventListener('load', () => document.body.setAttribute('data-probe', JSON.stringify({"
        "images: Array.from(document.images).map(i => [i.getAttribute('src').slice(-60), i.naturalWidth]), "
        "loaded: performance.getEntriesByType('resource').map(e => e.name)})));</script></body>",
    )
    (out / "probe.html").write_text(probe)
    dom = dump_dom((out / "probe.html").as_uri(), budget_ms=5000)
    found = re.search(r'data-probe="([^"]*)"', dom)
    assert found, dom[-2000:]
    result = json.loads(html_lib.unescape(found.group(1)))
    names = " ".join(src for src, _ in result["images"])
    assert "active_learning" in names and "per_class_iou" in names and "path" in names
    assert all(width > 0 for _, width in result["images"]), result["images"]
    assert [u for u in result["loaded"] if not u.startswith(("file:", "data:"))] == []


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
    assert parent.info.status == "FINISHED", "evaluate ends the parent run"
    assert len(client.get_metric_history(parent.info.run_id, "test/miou")) == 3
    assert 0 <= parent.data.metrics["final/miou"] <= 1
    # The acquisition score's signal: in each mission's run as its metrics.json has it, the mean in the parent.
    for i in range(2):
        (run,) = [r for r in runs if r.data.tags.get("ippal.step") == f"mission@{i}"]
        signal = json.loads((project / f"data/missions/mission_{i:02d}/metrics.json").read_text())["signal"]
        for part in ("collected", "test"):
            for key in ("auroc", "ece", "error_rate", "pixels"):
                assert run.data.metrics[f"signal/{part}_{key}"] == pytest.approx(signal[part][key], abs=1e-9)
    summary = json.loads((project / "metrics/summary.json").read_text())
    assert parent.data.metrics["signal/test_auroc"] == pytest.approx(summary["signal"]["test_auroc"], abs=1e-9)
    artifacts = {a.path for a in client.list_artifacts(parent.info.run_id, "results")}
    assert {"results/active_learning.png", "results/per_class_iou.png"} <= artifacts
    experiment = client.get_experiment_by_name("it")
    assert experiment.tags["mlflow.experimentKind"] == "custom_model_development"


def test_evaluate_runs_again_where_its_tracking_record_is_missing(project, tmp_path):
    """The record of logged results is an uncached, run-cache-free output: without it (a fresh clone,
    where data/ is absent) DVC must run evaluate, although metrics/ and plots/ are in place."""
    record = project / "data/tracking/evaluate.json"
    content = json.loads(record.read_text())
    assert content["mlflow"] == "logged" and content["experiment"] == "it" and len(content["experiment_key"]) == 16
    stage = next(s for s in dvc_stages(project) if s.name == "evaluate")
    out = next(o for o in stage.outs if o.def_path == "data/tracking/evaluate.json")
    assert not out.use_cache and out.persist, "uncached, and persist keeps evaluate out of the run-cache"
    kept = tmp_path / "evaluate.json"
    shutil.copy(record, kept)
    record.unlink()
    try:
        status = dvc(["status", "evaluate"], project).stdout
        assert "evaluate" in status and "deleted" in status and "data/tracking/evaluate.json" in status
    finally:
        shutil.copy(kept, record)
    assert dvc(["status"], project).stdout.strip().endswith("up to date.")


def dvc_stages(project: Path):
    from dvc.repo import Repo

    with Repo(str(project)) as repo:
        return list(repo.index.stages)


@pytest.mark.slow
def test_a_fresh_clone_logs_the_results_into_its_mlflow(project, tmp_path):
    """metrics/ and plots/ come from git in a clone, so DVC alone would skip evaluate there, and the
    clone's MLflow would get no test metrics. data/tracking/evaluate.json (uncached, not in git) makes
    evaluate run, and the parent gets them; dvc.lock and the committed results stay byte-identical."""
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "add", "-A"], cwd=project, check=True, env=env())
    subprocess.run([*git, "commit", "-qm", "results"], cwd=project, check=True, env=env())
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(project), str(clone)], check=True, env=env())
    assert not (clone / "data").exists()
    # params.yaml points at the original's database; a clone would start without one: set it aside.
    database = project / "mlflow.db"
    aside = tmp_path / "mlflow.db.original"
    shutil.move(database, aside)
    try:
        result = dvc(["repro"], clone)
        assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
        assert "Running stage 'evaluate'" in result.stdout
        # Read in a fresh process: this one's MLflow keeps pooled connections to the moved file.
        query = (
            "import json, sys; from mlflow.tracking import MlflowClient; c = MlflowClient(sys.argv[1]); "
            "runs = c.search_runs([c.get_experiment_by_name('it').experiment_id], "
            "\"tags.`ippal.step` = 'experiment'\"); "
            "print(json.dumps([[r.info.status, r.data.metrics, "
            "[m.step for m in c.get_metric_history(r.info.run_id, 'test/miou')]] for r in runs]))"
        )
        out = subprocess.run(
            [sys.executable, "-c", query, f"sqlite:///{database}"], capture_output=True, text=True, env=env()
        )
        assert out.returncode == 0, out.stderr[-2000:]
        parents = json.loads(out.stdout.strip().splitlines()[-1])
        assert len(parents) == 1
        status, metrics, steps = parents[0]
        assert status == "FINISHED" and 0 <= metrics["final/miou"] <= 1
        assert len(steps) == 3 and len(set(steps)) == 3, steps  # one point per iteration
    finally:
        database.unlink(missing_ok=True)
        shutil.move(aside, database)
    assert (clone / "dvc.lock").read_bytes() == (project / "dvc.lock").read_bytes()
    assert dvc(["status"], clone).stdout.strip().endswith("up to date.")
    changed = subprocess.run(["git", "status", "--porcelain"], cwd=clone, capture_output=True, text=True).stdout
    assert changed == "", changed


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
