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
import math
import os
import shutil
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from ippal.config.platform import fingerprint, here
from ippal.config.platform import key as platform_key
from ippal.config.platform import label as platform_label
from ippal.config.results import results_config, results_digest, set_aside_earlier_behaviour
from ippal.core.errors import DataError
from ippal.core.jsonio import read_json, write_json
from ippal.core.progress import Progress
from ippal.pipeline.chain import Step, run_steps, step_progress, steps
from ippal.pipeline.layout import Layout
from ippal.report.records import DIGEST_KEY, JOB_RECORD, PLATFORM_KEY, job_complete, record_is_of

logger = logging.getLogger(__name__)

SHARED_STAGES = {
    "tile_dataset": ("dataset", "uav.camera"),
    "pretrain": ("dataset", "uav.camera", "model", "pretrain"),
}


def shared_key(params: DictConfig, stage: str) -> str:
    parts = {k: OmegaConf.to_container(OmegaConf.select(params, k), resolve=True) for k in SHARED_STAGES[stage]}
    parts = set_aside_earlier_behaviour(parts)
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
                write_json(
                    marker,
                    {
                        "stage": step.stage,
                        "seconds": round(time.perf_counter() - started, 1),
                        PLATFORM_KEY: fingerprint(),
                    },
                )
                log(f"[{step.stage}] computed in {folder}")
            else:
                check_shared_platform(marker)
                log(f"[{step.stage}] reused from {folder}")
        for path in _outputs(shared, step.stage):
            _link(path, job_root / path.relative_to(folder))
        done.append(step.stage)
    return done


def check_shared_platform(marker: Path) -> None:
    """Refuse a shared stage (its ``complete.json``) computed on another platform than this machine's: a
    job linking a pre-training made elsewhere would record this machine for numbers it did not make. A
    marker written before platforms were recorded names none and is taken as this machine's.

    Raises:
        DataError: the marker names another platform (both are named, and what to do).
    """
    made_on = read_json(marker).get(PLATFORM_KEY)
    if made_on is not None and platform_key(made_on) != here():
        raise DataError(
            marker,
            f"this shared stage was computed on {platform_label(made_on)}, this machine is "
            f"{platform_label(fingerprint())}: its jobs would mix two platforms' numbers; give this machine "
            "a sweep.shared_dir of its own (or delete the folder to compute it here)",
        )


def finished_job(params: DictConfig, job_root: Path) -> bool:
    """Whether ``job_root`` holds the finished results of ``params`` (a sweep re-run skips the job).

    Finished: :data:`JOB_RECORD` and ``metrics/summary.json`` exist and the folder's ``params.yaml``
    equals ``params`` in every section but ``tracking`` (where a job logs does not change its results:
    a study resumed against a moved MLflow server does not run its finished jobs again), keys of
    :data:`ippal.config.results.ADDED_AT_EARLIER_BEHAVIOUR` at that value counting as absent. A job killed or
    failed midway has no record; it runs again from the first step it had not finished
    (:func:`steps_done_before`).
    """
    if not job_complete(job_root):
        return False
    same = results_config(OmegaConf.load(job_root / "params.yaml")) == results_config(params)
    return same and record_is_of(job_root, results_digest(params))


def prune_maps(job_root: Path) -> int:
    """Delete the fused terrain maps (``data/missions/mission_*/maps/``) of the *finished* job in ``job_root``;
    the bytes freed (0 for an unfinished job, whose later steps may still read them: ``label@i`` projects
    pseudo labels from them). Links shared with a copy of the job (:mod:`ippal.pipeline.reuse`) keep their
    data for the copy."""
    if not job_complete(job_root):
        return 0
    freed = 0
    for maps in sorted(Layout(job_root).missions.glob("mission_*/maps")):
        if maps.is_dir() and not maps.is_symlink():
            freed += sum(f.stat().st_size for f in maps.rglob("*") if f.is_file())
            shutil.rmtree(maps)
    return freed


STEP_SECONDS = "steps.json"
"""Seconds of each step a job folder's attempts finished, written after every step: a resumed job keeps the
steps of the attempt that was stopped, and its ``job.json`` their times."""

STEP_PLATFORM = "platform.json"
"""The platform (:func:`ippal.config.platform.fingerprint`) a job folder's attempts run on, written when an
attempt starts: a stopped attempt is resumed only on the same platform."""


def resumable_here(job_root: Path) -> bool:
    """Whether the steps an earlier attempt finished in ``job_root`` were computed on this machine's platform
    (or by an attempt that predates :data:`STEP_PLATFORM`, which is taken as this machine's)."""
    path = job_root / STEP_PLATFORM
    return not path.is_file() or platform_key(read_json(path)) == here()


def steps_done_before(params: DictConfig, job_root: Path, todo: list[Step]) -> dict[str, float]:
    """The steps (but ``evaluate``) that an earlier, stopped attempt of the same job in ``job_root`` finished
    (shared stages: linked), in order, with their seconds (NaN where not recorded); empty unless the folder's
    ``params.yaml`` has the same results config as ``params`` (:func:`results_config`).

    A step counts as finished when every output ``dvc.yaml`` declares for it exists: stages write their outputs
    atomically, so an output that exists is whole. Only a prefix of the chain counts (a later step is never
    trusted when an earlier one is missing); ``evaluate`` (seconds) always runs again.
    """
    from ippal.pipeline.guard import stage_outputs

    stored = job_root / "params.yaml"
    if not stored.is_file() or results_config(OmegaConf.load(stored)) != results_config(params):
        return {}
    if not resumable_here(job_root):
        logger.info("%s: an earlier attempt ran on another platform (%s): none of it resumed", job_root, STEP_PLATFORM)
        return {}
    recorded = read_json(job_root / STEP_SECONDS) if (job_root / STEP_SECONDS).is_file() else {}
    layout = Layout(job_root)
    done: dict[str, float] = {}
    for step in todo:
        name, _, item = step.stage.partition("@")
        if name == "evaluate" or not all(p.exists() for p in stage_outputs(layout, name, int(item) if item else None)):
            break
        done[step.stage] = float(recorded.get(step.stage, math.nan))
    return done


def run_job(
    params: DictConfig,
    job_root: Path,
    shared_root: Path | None = None,
    log: Callable[[str], None] = logger.info,
    resume: bool = True,
) -> dict[str, float]:
    """Run the experiment ``params`` in ``job_root``; returns seconds per step.

    Progress: a bar over the job's steps (shared ones included) labelled with the job folder's name,
    and a log line per step (the step's own summary and ``[stage] X s``).

    MLflow: the job's MLflow parent run ends FINISHED when every step succeeded, FAILED when one raised
    (KILLED on Ctrl-C), so that a sweep leaves no parent RUNNING.

    Resume (``resume``, the sweep's ``sweep.resume``): the steps that a stopped attempt of the same job
    finished in ``job_root`` are not run again (:func:`steps_done_before`); each step depends only on the
    files of the steps before it, so the job ends where an uninterrupted one would. As for finished jobs,
    code is not compared.
    """
    from ippal.pipeline.guard import clean_stage_temporaries
    from ippal.tracking.runs import end_experiment

    job_root.mkdir(parents=True, exist_ok=True)
    stored = job_root / "params.yaml"
    if stored.is_file() and results_config(OmegaConf.load(stored)) != results_config(params):
        # Another job's folder (two presets of one sweep folder give their jobs the same number): its
        # job.json and metrics would otherwise stand beside this job's params.yaml until this job ends, and a
        # stop midway would leave a folder that counts as this job finished with the other's results; its
        # later steps' outputs would count as this job's steps done.
        from ippal.pipeline.reuse import clear_job_folder

        log(f"{job_root.name}: the folder holds another job (its params.yaml differs): its files are removed")
        clear_job_folder(job_root)
    if not resumable_here(job_root):
        # An attempt on another platform: none of its outputs may count as a finished step, now or after
        # this attempt is stopped in turn (its platform.json will say this machine).
        from ippal.pipeline.reuse import clear_job_folder

        log(f"{job_root.name}: an earlier attempt ran on another platform: its outputs are removed, every step runs")
        clear_job_folder(job_root)
    todo = list(steps(params))
    earlier = steps_done_before(params, job_root, todo) if resume else {}
    if shared_root is not None:  # the shared stages are linked (or computed) by prepare_shared
        earlier = {k: v for k, v in earlier.items() if k not in SHARED_STAGES}
    for stage in earlier:
        log(f"[{stage}] done by an earlier attempt of this job (its outputs are in place): not run again")
    (job_root / "params.yaml").write_text(OmegaConf.to_yaml(params, sort_keys=False))
    write_json(job_root / STEP_PLATFORM, fingerprint())
    seconds: dict[str, float] = dict(earlier)

    def record_step(stage: str, took: float) -> None:
        seconds[stage] = took
        write_json(job_root / STEP_SECONDS, {k: round(v, 1) for k, v in seconds.items() if math.isfinite(v)})

    for step in todo:  # what a stopped attempt left half-written next to the outputs still to make
        name, _, item = step.stage.partition("@")
        if step.stage not in earlier and not (shared_root is not None and step.stage in SHARED_STAGES):
            clean_stage_temporaries(job_root, name, int(item) if item else None)

    try:
        with step_progress(len(todo), job_root.name) as progress:
            skipped = prepare_shared(params, job_root, shared_root, log, progress) if shared_root is not None else []
            run_steps(todo, params, job_root, progress, log, skip=[*skipped, *earlier], on_step=record_step)
    except KeyboardInterrupt:
        end_experiment(params, job_root, "KILLED")
        raise
    except Exception:
        end_experiment(params, job_root, "FAILED")
        raise
    end_experiment(params, job_root, "FINISHED")
    import torch

    record = {"seconds": {k: round(v, 1) for k, v in seconds.items() if math.isfinite(v)}, "shared": skipped}
    if earlier:
        record["resumed_after"] = list(earlier)  # steps an earlier attempt of this job finished
    record["threads"] = torch.get_num_threads()  # CPU results are bit-identical only for the same count
    record[DIGEST_KEY] = results_digest(params)
    record[PLATFORM_KEY] = fingerprint()  # CPU results repeat only on the same kind of machine
    write_json(job_root / JOB_RECORD, record)
    return seconds
