"""Helpers shared by the pipeline steps: typed config sections, evaluation of a checkpoint on a set."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from ippal.config.params import section, typed_section
from ippal.core.imageset import ImageSet
from ippal.learning.config import InferenceConfig, TrainConfig
from ippal.learning.inference import predict
from ippal.learning.metrics import SegmentationMetrics
from ippal.learning.models import Checkpoint, NetworkSpec


def network_spec(params: DictConfig) -> NetworkSpec:
    return NetworkSpec.from_config(section(params, "model"), "model")


def inference_config(params: DictConfig) -> InferenceConfig:
    return typed_section(params, "inference", InferenceConfig)


def train_config(params: DictConfig, key: str) -> TrainConfig:
    return typed_section(params, key, TrainConfig)


def dropout_rate(params: DictConfig) -> float:
    return float(OmegaConf.select(params, "model.dropout", default=0.0) or 0.0)


def set_threads() -> None:
    """Intra-op threads: ``OMP_NUM_THREADS`` when set (Ray, Slurm and parallel sweep jobs set it to the
    job's share of the cores), else every core this process may run on."""
    import os

    wanted = os.environ.get("OMP_NUM_THREADS", "").strip()
    if wanted.isdigit() and int(wanted) >= 1:
        torch.set_num_threads(int(wanted))
        return
    torch.set_num_threads(max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1))


def evaluate_checkpoint(
    checkpoint: Checkpoint,
    image_set: ImageSet,
    inference: InferenceConfig,
    ignore_index: int,
    bins: int = 20,
    batch: int = 32,
    seed: int = 0,
) -> dict[str, Any]:
    """Metrics of ``checkpoint`` on a labelled set under ``inference`` (MC dropout, ensemble, ...).

    MC-dropout masks are drawn from ``seed``, so that the same model always gives the same metrics.
    """
    assert image_set.labels is not None
    torch.manual_seed(seed)
    metrics = SegmentationMetrics(checkpoint.num_classes, ignore_index, bins)
    for start in range(0, len(image_set), batch):
        pred = predict(checkpoint.members, image_set.images[start : start + batch], inference)
        metrics.update(pred.probs, image_set.labels[start : start + batch])
    return metrics.compute(checkpoint.classes)


def constant_baseline(
    train_labels: np.ndarray, image_set: ImageSet, num_classes: int, ignore_index: int, class_names
) -> dict[str, Any]:
    """Metrics of predicting the most frequent training class everywhere (a floor to beat)."""
    assert image_set.labels is not None
    counts = np.bincount(train_labels[train_labels != ignore_index].ravel(), minlength=num_classes)
    metrics = SegmentationMetrics(num_classes, ignore_index)
    metrics.update(np.full(image_set.labels.shape, int(np.argmax(counts))), image_set.labels)
    out = metrics.compute(class_names)
    out["class"] = class_names[int(np.argmax(counts))]
    return out
