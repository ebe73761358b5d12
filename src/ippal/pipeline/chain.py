"""The experiment's step order, defined once: ``dvc.yaml`` mirrors it (checked by a test) and the
sweep runner executes it in-process, one job folder per configuration."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import partial
from pathlib import Path

from omegaconf import DictConfig

from ippal.config.params import section


@dataclass(frozen=True)
class Step:
    stage: str
    """The DVC stage name (``mission@3`` for foreach members)."""
    run: Callable[[DictConfig, Path], object]


def steps(params: DictConfig) -> Iterator[Step]:
    """Every step of the experiment configured by ``params``, in execution order."""
    from ippal.pipeline import evaluate, label, mission, pretrain, retrain, tile_dataset

    yield Step("tile_dataset", tile_dataset.run)
    yield Step("pretrain", pretrain.run)
    for item in section(params, "iterations"):
        i = int(item["i"])
        yield Step(f"mission@{i}", partial(mission.run, iteration=i))
        yield Step(f"label@{i}", partial(label.run, iteration=i))
        yield Step(f"retrain@{i}", partial(retrain.run, iteration=i))
    yield Step("evaluate", evaluate.run)


def run_chain(params: DictConfig, root: Path, log: Callable[[str], None] = print) -> dict[str, float]:
    """Run all steps in ``root``; returns seconds per stage."""
    seconds: dict[str, float] = {}
    for step in steps(params):
        started = time.perf_counter()
        step.run(params, root)
        seconds[step.stage] = time.perf_counter() - started
        log(f"[{step.stage}] {seconds[step.stage]:.1f} s")
    return seconds
