"""A sweep on a real local Ray cluster (``ray start --head`` on 127.0.0.1) through Hydra's Ray launcher
(``hydra/launcher=ray_cluster``), every job writing to one ``mlflow server``; the sweep is killed
midway, and the same command run again runs only the jobs that had not finished.

The cluster is set up the way docs/sweeps.md tells a user to: the project importable on the workers
through ``PYTHONPATH`` exported before ``ray start`` (no ``IPPAL_ROOT``, started in another folder
than the sweep), a token shared by the cluster and the driver (``RAY_AUTH_TOKEN``), and, on this one
machine, ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0`` so that every Ray server listens on 127.0.0.1 only.
Teardown runs ``ray stop --force``, which stops every Ray process of this user on the machine.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import psutil
import pytest
from mlflow.tracking import MlflowClient

from tests.integration.servers import free_port, mlflow_server
from tests.test_sweep import sweep_command, sweep_env

pytestmark = pytest.mark.slow

RAY = Path(sys.executable).parent / "ray"
SEEDS = (0, 1, 2)
"""Three jobs on two CPUs (one CPU per job): two run at once, the third waits for a free CPU, so
the sweep is still running when the first job finishes."""


def _require_ray() -> None:
    for module in ("ray", "hydra_plugins.hydra_ray_launcher"):
        if importlib.util.find_spec(module) is None:
            pytest.skip(f"{module} is not installed (pip install -e '.[ray]')")


@dataclass(frozen=True)
class RayCluster:
    address: str
    """HOST:PORT of the head node's GCS (``hydra.launcher.ray.init.address``)."""
    env: dict[str, str]
    """What a driver needs to join: the cluster's token, loopback addresses."""
    temp_dir: Path
    """Ray's session files; also the folder ``ray start`` ran in (and so its workers' folder)."""

    def running_jobs(self) -> list[psutil.Process]:
        """The worker processes running a sweep job (their title is ``ray::_run_job``) on this cluster."""
        raylets = [
            p
            for p in psutil.process_iter(["name", "cmdline"])
            if p.info["name"] == "raylet" and any(str(self.temp_dir) in a for a in p.info["cmdline"] or [])
        ]
        jobs = []
        for raylet in raylets:
            with contextlib.suppress(psutil.NoSuchProcess):
                for child in raylet.children():
                    with contextlib.suppress(psutil.NoSuchProcess):
                        if " ".join(child.cmdline()).startswith("ray::_run_job"):
                            jobs.append(child)
        return jobs


def _ray(args: list[str], env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(RAY), *args], env=env, cwd=cwd, capture_output=True, text=True, timeout=180)


@contextlib.contextmanager
def ray_cluster(project_root: Path, num_cpus: int) -> Iterator[RayCluster]:
    """A one-node cluster on 127.0.0.1 with ``num_cpus`` CPUs, a 100 MB object store, no dashboard."""
    # Short: Ray's unix sockets live under it (a socket path has at most 107 characters).
    temp_dir = Path(tempfile.mkdtemp(prefix="ippal-ray-", dir="/tmp"))
    env = {k: v for k, v in os.environ.items() if k not in ("IPPAL_ROOT", "RAY_ADDRESS")}
    env.update(
        RAY_AUTH_TOKEN=secrets.token_hex(16),
        RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0",  # single node: every server on 127.0.0.1, not all interfaces
        RAY_USAGE_STATS_ENABLED="0",
    )
    workers = {**env, "PYTHONPATH": os.pathsep.join([str(project_root / "src"), env.get("PYTHONPATH", "")])}
    port = free_port()
    start = [
        "start",
        "--head",
        "--node-ip-address=127.0.0.1",
        f"--port={port}",
        f"--num-cpus={num_cpus}",
        "--num-gpus=0",
        "--object-store-memory=100000000",
        "--include-dashboard=false",
        f"--dashboard-port={free_port()}",  # a minimal dashboard head still starts
        f"--ray-client-server-port={free_port()}",
        f"--temp-dir={temp_dir}",
        "--disable-usage-stats",
    ]
    try:
        started = _ray(start, workers, temp_dir)
        assert started.returncode == 0, started.stdout[-3000:] + started.stderr[-3000:]
        yield RayCluster(f"127.0.0.1:{port}", env, temp_dir)
    finally:
        _ray(["stop", "--force"], env, temp_dir)
        shutil.rmtree(temp_dir, ignore_errors=True)


def _wait(condition, timeout: float, what: str, process: subprocess.Popen | None = None, log: Path | None = None):
    deadline = time.time() + timeout
    while not condition():
        if process is not None and process.poll() is not None:
            pytest.fail(
                f"the sweep exited ({process.returncode}) before {what}:\n{log.read_text()[-4000:] if log else ''}"
            )
        assert time.time() < deadline, f"not within {timeout:.0f} s: {what}"
        time.sleep(0.2)


def test_a_killed_sweep_on_a_ray_cluster_resumes_without_rerunning_finished_jobs(project_root, tmp_path):
    _require_ray()
    study = tmp_path / "study"
    study.mkdir()
    folder = study / "sweeps" / "ray"
    jobs = [f"{n}-coverage-bald_mc-synthetic-s{seed}" for n, seed in enumerate(SEEDS)]
    with (
        ray_cluster(project_root, num_cpus=2) as cluster,
        mlflow_server(tmp_path / "mlflow.db", free_port(), artifacts=tmp_path / "mlartifacts") as uri,
    ):
        command = sweep_command(
            "hydra/launcher=ray_cluster",
            f"hydra.launcher.ray.init.address={cluster.address}",
            "hydra.launcher.ray.remote.num_cpus=1",
            "planner=coverage",
            "seed=" + ",".join(map(str, SEEDS)),
            "sweep.name=ray",
            f"tracking.uri={uri}",
        )
        env = sweep_env(project_root, **cluster.env)

        # 1. The sweep, killed (SIGKILL, as a lost session) as soon as its first job has finished.
        log = tmp_path / "first.log"
        with open(log, "w") as out:
            driver = subprocess.Popen(command, cwd=study, env=env, stdout=out, stderr=out, start_new_session=True)
        try:
            _wait(lambda: any(folder.glob("*/job.json")), 600, "a job finished", driver, log)
        finally:
            os.killpg(driver.pid, signal.SIGKILL)
            driver.wait()
        killed_at_ms = int(time.time() * 1000)
        # Ray stops the jobs of a driver that died (nothing writes into the folders from here on).
        _wait(lambda: not cluster.running_jobs(), 90, "Ray stopped the dead driver's jobs")
        finished = {
            job: (folder / job / "job.json").stat().st_mtime_ns for job in jobs if (folder / job / "job.json").exists()
        }
        assert finished and len(finished) < len(jobs), finished
        assert not (cluster.temp_dir / "sweeps").exists(), (
            "job folders are made in the sweep's folder, not the worker's"
        )

        # 2. The same command again: the finished jobs are skipped, the others run to the end.
        again = subprocess.run(command, cwd=study, env=env, capture_output=True, text=True, timeout=900)
        assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-4000:]
        for job in jobs:
            summary = json.loads((folder / job / "metrics" / "summary.json").read_text())
            assert summary["labelled_images"] > 0, job
            skipped = f"job {job} finished before with this config (job.json): not run again"
            assert (skipped in (folder / job / "sweep.log").read_text()) == (job in finished), job
            if job in finished:
                assert (folder / job / "job.json").stat().st_mtime_ns == finished[job], f"{job} was run again"
        assert f"({len(jobs)} jobs)" in (folder / "report.md").read_text()

        # 3. MLflow (through the one server): a FINISHED parent per job, nothing left RUNNING, and
        # no step of a finished job logged again.
        client = MlflowClient(uri)
        runs = client.search_runs([client.get_experiment_by_name("ray").experiment_id], max_results=1000)
        parents = {r.data.tags["seed"]: r for r in runs if r.data.tags.get("ippal.step") == "experiment"}
        assert sorted(parents) == [str(s) for s in SEEDS]
        assert not [r.info.run_name for r in runs if r.info.status == "RUNNING"]
        for n, seed in enumerate(SEEDS):
            parent = parents[str(seed)]
            assert parent.info.status == "FINISHED" and "final/miou" in parent.data.metrics
            children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parent.info.run_id]
            evaluated = [r for r in children if r.data.tags["ippal.step"] == "evaluate" and r.info.status == "FINISHED"]
            assert len(evaluated) == 1, seed
            later = [r.data.tags["ippal.step"] for r in children if r.info.start_time > killed_at_ms]
            if jobs[n] in finished:
                assert not later, (seed, later)
            else:
                assert "evaluate" in later, (seed, later)
