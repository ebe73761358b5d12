"""Parent and child runs across DVC stage processes.

Each stage is a separate process, so the parent run cannot be held open. Instead every stage finds
(or creates) the parent run whose tag ``ippal.experiment_key`` is the hash of the experiment's
configuration (everything but the tracking settings): one parent per configuration, shared by all its
stages and by re-runs. Child runs are named after the stage (``pretrain``, ``mission@3``); a child
left RUNNING by a killed stage is marked KILLED when the stage runs again.

The parent is RUNNING until its results are in: ``evaluate`` ends it FINISHED (a sweep job ends it
with the job's status, :func:`end_experiment`); a failing step marks it FAILED, and the next step of
that configuration sets it RUNNING again.

DVC's ``metrics/`` and ``plots/`` files are the record of truth (DVC skips cached stages); MLflow
mirrors them and carries the pictures.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import subprocess
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from ippal.tracking.config import TrackingConfig
from ippal.tracking.store import ensure_experiment, open_client, ui_link

log = logging.getLogger(__name__)

EXPERIMENT_KEY = "ippal.experiment_key"
STEP_TAG = "ippal.step"


def experiment_key(params: DictConfig) -> str:
    data = OmegaConf.to_container(params, resolve=True)
    assert isinstance(data, dict)
    data = {k: v for k, v in data.items() if k not in ("tracking", "iterations")}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def git_commit(root: Path) -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5)
        return out.stdout.strip() if out.returncode == 0 else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def experiment_tags(params: DictConfig) -> dict[str, str]:
    def pick(key: str, default: str = "") -> str:
        value = OmegaConf.select(params, key, default=None)
        return default if value is None else str(value)

    return {
        "planner": pick("planner.name", "none"),
        "acquisition": pick("acquisition.name", "none"),
        "dataset": pick("dataset.name"),
        "model": pick("model.name", pick("model._target_")),
        "seed": pick("seed"),
    }


def flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    out: dict[str, str] = {}
    for k, v in data.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, f"{key}."))
        else:
            out[key] = json.dumps(v) if isinstance(v, (list, dict)) else str(v)
    return out


@dataclass
class RunHandle:
    """A child run: the client, its id, and helpers to log into it."""

    client: Any
    run_id: str
    parent_id: str
    experiment_id: str

    def log_metrics(self, metrics: Mapping[str, float], step: int | None = None) -> None:
        import math

        from mlflow.entities import Metric

        ts = _now_ms()
        batch = [
            Metric(k, float(v), ts, step or 0)
            for k, v in metrics.items()
            if isinstance(v, (int, float)) and math.isfinite(float(v))
        ]
        if batch:
            self.client.log_batch(self.run_id, metrics=batch)

    def log_params(self, params: Mapping[str, Any]) -> None:
        from mlflow.entities import Param

        items = [Param(k, str(v)[:6000]) for k, v in params.items()]
        for start in range(0, len(items), 100):
            self.client.log_batch(self.run_id, params=items[start : start + 100])

    def log_artifact(self, path: str | os.PathLike[str], artifact_path: str | None = None) -> None:
        self.client.log_artifact(self.run_id, str(path), artifact_path)

    def log_artifacts(self, folder: str | os.PathLike[str], artifact_path: str | None = None) -> None:
        self.client.log_artifacts(self.run_id, str(folder), artifact_path)


def _now_ms() -> int:
    import time

    return int(time.time() * 1000)


class Tracker:
    """Creates the study experiment, the configuration's parent run and step runs."""

    def __init__(self, cfg: TrackingConfig, params: DictConfig, root: Path) -> None:
        os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
        os.environ.setdefault("DO_NOT_TRACK", "true")
        self.cfg = cfg
        self.params = params
        self.root = root
        self.uri = cfg.resolved_uri(root)
        # A SQLite database is created under a file lock; a server is probed before any work.
        self.client = open_client(self.uri, "tracking.uri")
        self.experiment_id = self._experiment()
        self.key = experiment_key(params)
        self.parent_id = self._parent()

    def _experiment(self) -> str:
        artifacts = (self.root / "mlartifacts").resolve().as_uri() if self.uri.startswith("sqlite") else None
        return ensure_experiment(self.client, self.cfg.experiment, artifacts)

    def _parent(self) -> str:
        runs = self.client.search_runs(
            [self.experiment_id],
            f"tags.`{EXPERIMENT_KEY}` = '{self.key}' and tags.`{STEP_TAG}` = 'experiment'",
            max_results=1,
            order_by=["attributes.start_time ASC"],
        )
        if runs:
            return runs[0].info.run_id
        tags = {
            **experiment_tags(self.params),
            EXPERIMENT_KEY: self.key,
            STEP_TAG: "experiment",
            "git_commit": git_commit(self.root),
            "dvc.exp": os.environ.get("DVC_EXP_NAME", ""),
        }
        name = "-".join(tags[k] for k in ("planner", "acquisition", "dataset")) + f"-s{tags['seed']}"
        run = self.client.create_run(self.experiment_id, tags=tags, run_name=name)
        handle = RunHandle(self.client, run.info.run_id, run.info.run_id, self.experiment_id)
        data = OmegaConf.to_container(self.params, resolve=True)
        assert isinstance(data, dict)
        handle.log_params(flatten({k: v for k, v in data.items() if k != "iterations"}))
        return run.info.run_id

    @contextlib.contextmanager
    def step(self, name: str, params: Mapping[str, Any] | None = None) -> Iterator[RunHandle]:
        """A child run for one step; FINISHED on success, FAILED on an exception."""
        stale = self.client.search_runs(
            [self.experiment_id],
            f"tags.`mlflow.parentRunId` = '{self.parent_id}' and "
            f"tags.`{STEP_TAG}` = '{name}' and attributes.status = 'RUNNING'",
        )
        for run in stale:
            self.client.set_terminated(run.info.run_id, "KILLED")
        if self.client.get_run(self.parent_id).info.status in ("FAILED", "KILLED"):
            self.client.update_run(self.parent_id, status="RUNNING")  # a failed experiment is retried
        tags = {
            "mlflow.parentRunId": self.parent_id,
            STEP_TAG: name,
            EXPERIMENT_KEY: self.key,
            "dvc.stage": os.environ.get("DVC_STAGE", ""),
            **experiment_tags(self.params),
        }
        run = self.client.create_run(self.experiment_id, tags=tags, run_name=name)
        handle = RunHandle(self.client, run.info.run_id, self.parent_id, self.experiment_id)
        if params:
            handle.log_params(flatten(params))
        try:
            yield handle
        except BaseException as exc:
            status = "KILLED" if isinstance(exc, KeyboardInterrupt) else "FAILED"
            self.client.set_terminated(run.info.run_id, status)
            self.client.set_terminated(self.parent_id, status)
            raise
        self.client.set_terminated(run.info.run_id, "FINISHED")

    def end_parent(self, status: str = "FINISHED") -> None:
        """End the parent run: FINISHED when its results are logged, FAILED / KILLED when a job stopped."""
        self.client.set_terminated(self.parent_id, status)

    def link(self) -> str:
        """The MLflow UI address of the parent run (model-training view)."""
        return ui_link(self.uri, self.experiment_id, self.parent_id)

    def lightning_logger(self, handle: RunHandle):
        """A Lightning MLFlowLogger writing into ``handle``'s run (metric curves of a fit)."""
        from lightning.pytorch.loggers import MLFlowLogger

        return MLFlowLogger(
            experiment_name=self.cfg.experiment, tracking_uri=self.uri, run_id=handle.run_id, log_model=False
        )

    def parent(self) -> RunHandle:
        return RunHandle(self.client, self.parent_id, self.parent_id, self.experiment_id)


def tracker_for(params: DictConfig, root: Path) -> Tracker | None:
    """The configuration's tracker (its parent run found or created), None when tracking is off.

    Creating it opens the store: an unreachable server or a broken database stops here, before the
    step's work.
    """
    from ippal.config.params import typed_section

    cfg = typed_section(params, "tracking", TrackingConfig, required=False)
    return Tracker(cfg, params, root) if cfg.enabled else None


@contextlib.contextmanager
def tracked_step(
    params: DictConfig,
    root: Path,
    name: str,
    step_params: Mapping[str, Any] | None = None,
    tracker: Tracker | None = None,
) -> Iterator[tuple[Tracker | None, RunHandle | None]]:
    """``(tracker, run)`` for a step, or ``(None, None)`` when ``tracking.enabled`` is false.

    ``tracker``: one opened earlier with :func:`tracker_for` (to fail fast before the work).
    """
    tracker = tracker or tracker_for(params, root)
    if tracker is None:
        yield None, None
        return
    with tracker.step(name, step_params) as handle:
        yield tracker, handle


def end_experiment(params: DictConfig, root: Path, status: str) -> None:
    """End the configuration's parent run with ``status`` (a sweep job's outcome); no-op when off.

    On a failure path (``status`` not FINISHED) a tracking error is logged, not raised, so that it
    does not hide the job's own error.
    """
    try:
        tracker = tracker_for(params, root)
        if tracker is not None:
            tracker.end_parent(status)
    except Exception as exc:
        if status == "FINISHED":
            raise
        log.warning("could not mark the MLflow parent run %s: %s", status, exc)
