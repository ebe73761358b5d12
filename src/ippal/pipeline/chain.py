"""The experiment's step order, defined once: ``dvc.yaml`` mirrors it (checked by a test) and the
sweep runner executes it in-process, one job folder per configuration."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Collection, Iterator
from dataclasses import dataclass
from functools import partial
from importlib import import_module
from pathlib import Path

from omegaconf import DictConfig

from ippal.config.params import section
from ippal.core.progress import Progress

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Step:
    stage: str
    """The DVC stage name (``mission@3`` for foreach members)."""
    run: Callable[[DictConfig, Path], object]


def _stage_run(module: str) -> Callable[..., object]:
    """``ippal.pipeline.<module>.run``, imported when first called: listing the steps (a sweep that only
    restores, copies or checks its jobs) does not import the training stack (Lightning takes seconds)."""

    def run(params: DictConfig, root: Path, **kwargs: object) -> object:
        return import_module(f"ippal.pipeline.{module}").run(params, root, **kwargs)

    run.__qualname__ = f"ippal.pipeline.{module}.run"
    return run


def steps(params: DictConfig) -> Iterator[Step]:
    """Every step of the experiment configured by ``params``, in execution order."""
    yield Step("tile_dataset", _stage_run("tile_dataset"))
    yield Step("pretrain", _stage_run("pretrain"))
    for item in section(params, "iterations"):
        i = int(item["i"])
        yield Step(f"mission@{i}", partial(_stage_run("mission"), iteration=i))
        yield Step(f"label@{i}", partial(_stage_run("label"), iteration=i))
        yield Step(f"retrain@{i}", partial(_stage_run("retrain"), iteration=i))
    yield Step("evaluate", _stage_run("evaluate"))


def step_progress(total: int, desc: str) -> Progress:
    """A bar over the steps of a chain or sweep job (no periodic lines: every step logs its own)."""
    return Progress(total, desc, logger, unit="steps", every_s=None, leave=True)


def run_steps(
    todo: list[Step],
    params: DictConfig,
    root: Path,
    progress: Progress,
    log: Callable[[str], None],
    skip: Collection[str] = (),
    on_step: Callable[[str, float], None] | None = None,
) -> dict[str, float]:
    """Run ``todo`` in ``root`` (but the stages in ``skip``), advancing ``progress``; seconds per stage.
    ``on_step(stage, seconds)`` is called after each step that ran."""
    seconds: dict[str, float] = {}
    for done, step in enumerate(todo):
        if step.stage in skip:
            continue
        progress.update(done, stage=step.stage)
        started = time.perf_counter()
        step.run(params, root)
        seconds[step.stage] = time.perf_counter() - started
        log(f"[{step.stage}] {seconds[step.stage]:.1f} s")
        if on_step is not None:
            on_step(step.stage, seconds[step.stage])
    progress.update(len(todo), stage="done")
    return seconds


def run_chain(params: DictConfig, root: Path, log: Callable[[str], None] = logger.info) -> dict[str, float]:
    """Run all steps in ``root``; returns seconds per stage."""
    todo = list(steps(params))
    with step_progress(len(todo), root.name) as progress:
        return run_steps(todo, params, root, progress, log)
