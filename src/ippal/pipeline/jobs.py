"""Running whole experiments in a folder of their own (sweep jobs), reusing shared stage outputs.

A job folder gets the same ``data/``, ``metrics/`` and ``plots/`` layout as the project. The stages that
do not depend on the planner, acquisition function or experiment seed (``tile_dataset`` and
``pretrain``) are computed once per configuration in a shared folder, keyed by a hash of the config
sections they read, and linked into every job that needs them; a file lock makes parallel jobs wait
for the one computing them.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import json
import logging
import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from ippal.core.jsonio import write_json
from ippal.core.progress import Progress
from ippal.pipeline.chain import run_steps, step_progress, steps
from ippal.pipeline.layout import Layout
from ippal.report.records import JOB_RECORD, job_complete

logger = logging.getLogger(__name__)

SHARED_STAGES = {
    "tile_dataset": ("dataset", "uav.camera"),
    "pretrain": ("dataset", "uav.camera", "model", "pretrain"),
}


ADDED_AT_EARLIER_BEHAVIOUR: dict[str, Any] = {
    "annotator": {"_target_": "ippal.labelling.annotators.DenseAnnotator", "name": "dense"},
    "labelling.tool": "png",
    "labelling.pseudo_labels": {
        "enabled": False,
        "min_probability": 0.9,
        "max_score_quantile": 0.2,
        "fraction": 0.05,
        "class_balanced": True,
    },
    "evaluation.cost_axis": "images",
    "train.pseudo_label_weight": 1.0,
    "pretrain.train.pseudo_label_weight": 1.0,
}
"""Config keys added (issue 13) after study jobs had finished, with the value under which the code computes
what it computed before they existed: dense labels, no pseudo labels, PNG labelling, the images axis. Shown
bit for bit: the default run re-made with them gives the earlier test metrics at every iteration
(docs/benchmarks.md). A job config that lacks such a key is taken to hold this value, so a study resumed
with newer code does not run its finished jobs again, and shared stages keep their folders; a key at any
other value is a different job. Extend this only with the same evidence."""


def _set_aside_earlier_behaviour(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` (a plain config) without the :data:`ADDED_AT_EARLIER_BEHAVIOUR` keys that hold that value."""
    out = json.loads(json.dumps(data))
    for dotted, value in ADDED_AT_EARLIER_BEHAVIOUR.items():
        *parents, leaf = dotted.split(".")
        node = out
        for name in parents:
            node = node.get(name) if isinstance(node, dict) else None
        if isinstance(node, dict) and leaf in node and node[leaf] == value:
            del node[leaf]
    return out


def shared_key(params: DictConfig, stage: str) -> str:
    parts = {k: OmegaConf.to_container(OmegaConf.select(params, k), resolve=True) for k in SHARED_STAGES[stage]}
    parts = _set_aside_earlier_behaviour(parts)
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:12]


def _outputs(layout: Layout, stage: str) -> list[Path]:
    if stage == "tile_dataset":
        return [layout.world, layout.sets, layout.labelled(-1), layout.pictures / "tile_dataset"]
    return [layout.model(0)]


@contextlib.contextmanager
def _locked(path: Path, on_wait: Callable[[], None] | None = None) -> Iterator[None]:
    """Hold an exclusive lock on ``path``; ``on_wait()`` is called first if another process holds it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            if on_wait is not None:
                on_wait()
            fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _link(source: Path, target: Path) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    if target.is_symlink() or target.exists():
        return
    os.symlink(source.resolve(), target)


def prepare_shared(
    params: DictConfig,
    job_root: Path,
    shared_root: Path,
    log: Callable[[str], None] = logger.info,
    progress: Progress | None = None,
) -> list[str]:
    """Compute (or reuse) the shared stages and link their outputs into ``job_root``; their names."""
    done = []
    for step in steps(params):
        if step.stage not in SHARED_STAGES:
            continue
        if progress is not None:
            progress.update(len(done), stage=step.stage)
        folder = shared_root / f"{step.stage}-{shared_key(params, step.stage)}"
        shared = Layout(folder)
        # Waiting for another job's pre-training can take as long as pre-training: say so in the log.
        waiting = functools.partial(log, f"[{step.stage}] waiting for another job computing it in {folder}")
        with _locked(shared_root / f".{folder.name}.lock", waiting):
            marker = folder / "complete.json"
            if not marker.exists():
                if step.stage == "pretrain":  # pretraining reads the sets: link them first
                    for path in _outputs(shared, "tile_dataset"):
                        _link(job_root / path.relative_to(folder), path)
                started = time.perf_counter()
                step.run(params, folder)
                write_json(marker, {"stage": step.stage, "seconds": round(time.perf_counter() - started, 1)})
                log(f"[{step.stage}] computed in {folder}")
            else:
                log(f"[{step.stage}] reused from {folder}")
        for path in _outputs(shared, step.stage):
            _link(path, job_root / path.relative_to(folder))
        done.append(step.stage)
    return done


def finished_job(params: DictConfig, job_root: Path) -> bool:
    """Whether ``job_root`` holds the finished results of ``params`` (a sweep re-run skips the job).

    Finished: :data:`JOB_RECORD` and ``metrics/summary.json`` exist and the folder's ``params.yaml``
    equals ``params`` in every section but ``tracking`` (where a job logs does not change its results:
    a study resumed against a moved MLflow server does not run its finished jobs again), keys of
    :data:`ADDED_AT_EARLIER_BEHAVIOUR` at that value counting as absent. A job killed or failed midway
    has no record and runs again from its first step.
    """
    if not job_complete(job_root):
        return False
    return results_config(OmegaConf.load(job_root / "params.yaml")) == results_config(params)


def results_config(config: DictConfig) -> dict:
    """What a job's results depend on: ``config`` resolved, without ``tracking`` and with the keys of
    :data:`ADDED_AT_EARLIER_BEHAVIOUR` at that value left out. Two jobs with equal results configs
    compute the same results (:func:`finished_job`, :mod:`ippal.pipeline.reuse`)."""
    data = OmegaConf.to_container(config, resolve=True)
    assert isinstance(data, dict)
    data.pop("tracking", None)
    return _set_aside_earlier_behaviour(data)


def run_job(
    params: DictConfig, job_root: Path, shared_root: Path | None = None, log: Callable[[str], None] = logger.info
) -> dict[str, float]:
    """Run the experiment ``params`` in ``job_root``; returns seconds per step.

    Progress: a bar over the job's steps (shared ones included) labelled with the job folder's name,
    and a log line per step (the step's own summary and ``[stage] X s``).

    MLflow: the job's MLflow parent run ends FINISHED when every step succeeded, FAILED when one raised
    (KILLED on Ctrl-C), so that a sweep leaves no parent RUNNING.
    """
    from ippal.tracking.runs import end_experiment

    job_root.mkdir(parents=True, exist_ok=True)
    (job_root / "params.yaml").write_text(OmegaConf.to_yaml(params, sort_keys=False))
    todo = list(steps(params))
    try:
        with step_progress(len(todo), job_root.name) as progress:
            skipped = prepare_shared(params, job_root, shared_root, log, progress) if shared_root is not None else []
            seconds = run_steps(todo, params, job_root, progress, log, skip=skipped)
    except KeyboardInterrupt:
        end_experiment(params, job_root, "KILLED")
        raise
    except Exception:
        end_experiment(params, job_root, "FAILED")
        raise
    end_experiment(params, job_root, "FINISHED")
    import torch

    record = {"seconds": {k: round(v, 1) for k, v in seconds.items()}, "shared": skipped}
    record["threads"] = torch.get_num_threads()  # CPU results are bit-identical only for the same count
    write_json(job_root / JOB_RECORD, record)
    return seconds
