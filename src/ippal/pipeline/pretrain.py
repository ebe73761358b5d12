"""Step ``pretrain``: train the network on the pre-training domain; it starts every re-training.

Outputs ``data/models/model_00/``: ``model.pt`` (the checkpoint), ``metrics.json`` (validation
metrics on the pre-training domain and, as the domain gap missions must close, on the target's
validation set; a constant-class baseline for both) and ``history.json`` (validation curve).
If the target's classes differ from the pre-training classes, the classifier head is replaced
by a freshly initialised one for the target classes (as Cityscapes -> Potsdam in the paper).

``pretrain.enabled: false`` trains nothing: ``model_00`` is the network initialised from
``pretrain.seed`` for the target's classes (:func:`~ippal.learning.models.new_checkpoint`, the same
weights every time), so every re-training starts from random weights. Its metrics hold the
random network's validation scores and ``steps: 0``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from ippal.config.params import section
from ippal.core.atomic import atomic_output_dir
from ippal.core.imageset import ImageSet
from ippal.core.jsonio import write_json
from ippal.core.seeding import derive_seed
from ippal.learning.models import new_checkpoint
from ippal.learning.training import fit
from ippal.pipeline.common import (
    constant_baseline,
    dropout_rate,
    evaluate_checkpoint,
    inference_config,
    network_spec,
    set_threads,
    train_config,
)
from ippal.pipeline.layout import Layout
from ippal.tracking.runs import tracked_step
from ippal.world.classes import ClassSet

logger = logging.getLogger(__name__)


def run(params: DictConfig, root: Path) -> dict:
    set_threads()
    layout = Layout(root)
    spec = network_spec(params)
    cfg = train_config(params, "pretrain.train")
    seed = int(section(params, "pretrain.seed"))
    train_set = ImageSet.load(layout.set("pretrain"), require_labels=True)
    val_set = ImageSet.load(layout.set("pretrain_val"), require_labels=True)
    target_val = ImageSet.load(layout.set("val"), require_labels=True)
    source_classes = ClassSet.from_dict(train_set.meta["classes"])
    target_classes = ClassSet.from_dict(target_val.meta["classes"])
    if not bool(section(params, "pretrain.enabled")):
        return _random_init(params, layout, spec, seed, target_classes)

    checkpoint = new_checkpoint(spec, source_classes.names, seed)
    step_params = {"model": spec.to_dict(), "pretrain": OmegaConf.to_container(section(params, "pretrain"))}
    with tracked_step(params, root, "pretrain", step_params) as (tracker, run):
        lightning_logger = tracker.lightning_logger(run) if tracker and run else None
        result = fit(
            checkpoint,
            train_set,
            val_set,
            cfg,
            source_classes.ignore_index,
            seed,
            dropout_rate(params),
            lightning_logger,
            label="pretrain",
        )
        deterministic = dataclasses.replace(inference_config(params), method="deterministic")
        own = evaluate_checkpoint(checkpoint, val_set, deterministic, source_classes.ignore_index)
        metrics = {
            "train_images": len(train_set),
            "steps": result.steps,
            "pretrain_val": own,
            "pretrain_val_constant_baseline": constant_baseline(
                train_set.labels, val_set, source_classes.num_classes, source_classes.ignore_index, source_classes.names
            ),
        }
        if source_classes.names == target_classes.names:
            metrics["target_val"] = evaluate_checkpoint(
                checkpoint, target_val, deterministic, target_classes.ignore_index
            )
        else:
            torch.manual_seed(derive_seed(seed, "head"))
            for member in checkpoint.members:
                member.replace_classifier(target_classes.num_classes)
            checkpoint.classes = target_classes.names
            checkpoint.meta["head_replaced"] = {"from": list(source_classes.names), "to": list(target_classes.names)}
            metrics["target_val"] = None
        checkpoint.meta.update({"stage": "pretrain", "source_classes": list(source_classes.names)})
        with atomic_output_dir(layout.model(0)) as tmp:
            checkpoint.save(tmp / "model.pt")
            write_json(tmp / "metrics.json", metrics)
            write_json(tmp / "history.json", result.history)
        if run is not None:
            run.log_metrics({**_flat_scores(metrics), "seconds": result.seconds})
            if tracker.cfg.log_models:
                run.log_artifacts(layout.model(0), "model")
    logger.info(_summary(metrics, result.seconds))
    return metrics


def _random_init(params: DictConfig, layout: Layout, spec, seed: int, classes: ClassSet) -> dict:
    """``model_00`` = the network initialised from ``seed`` for the target classes, untrained."""
    started = time.perf_counter()
    target_val = ImageSet.load(layout.set("val"), require_labels=True)
    checkpoint = new_checkpoint(spec, classes.names, seed)
    checkpoint.meta.update({"stage": "pretrain", "init": "random", "train_images": 0})
    deterministic = dataclasses.replace(inference_config(params), method="deterministic")
    metrics = {
        "init": "random",
        "train_images": 0,
        "steps": 0,
        "target_val": evaluate_checkpoint(checkpoint, target_val, deterministic, classes.ignore_index),
    }
    step_params = {"model": spec.to_dict(), "pretrain": OmegaConf.to_container(section(params, "pretrain"))}
    with tracked_step(params, layout.root, "pretrain", step_params) as (tracker, run):
        with atomic_output_dir(layout.model(0)) as tmp:
            checkpoint.save(tmp / "model.pt")
            write_json(tmp / "metrics.json", metrics)
            write_json(tmp / "history.json", [])
        if run is not None:
            run.log_metrics({**_flat_scores(metrics), "seconds": time.perf_counter() - started})
            if tracker.cfg.log_models:
                run.log_artifacts(layout.model(0), "model")
    t = metrics["target_val"]
    logger.info(
        f"pretrain.enabled=false: model_00 is the network initialised from pretrain.seed = {seed}, untrained "
        f"(target val mIoU {t['miou']:.3f}, accuracy {t['accuracy']:.3f})"
    )
    return metrics


def _flat_scores(metrics: dict) -> dict[str, float]:
    out = {}
    for part in ("pretrain_val", "pretrain_val_constant_baseline", "target_val"):
        m = metrics.get(part)
        if m:
            for k in ("miou", "accuracy", "f1", "ece"):
                if isinstance(m.get(k), float) and math.isfinite(m[k]):
                    out[f"{part}/{k}"] = m[k]
    return out


def _summary(metrics: dict, seconds: float) -> str:
    own, base = metrics["pretrain_val"], metrics["pretrain_val_constant_baseline"]
    lines = [
        f"pre-trained on {metrics['train_images']} images, {metrics['steps']} steps, {seconds:.1f} s",
        f"  own domain  mIoU {own['miou']:.3f}  accuracy {own['accuracy']:.3f}   "
        f"(constant '{base['class']}': mIoU {base['miou']:.3f}, accuracy {base['accuracy']:.3f})",
    ]
    if metrics.get("target_val"):
        t = metrics["target_val"]
        lines.append(f"  target val  mIoU {t['miou']:.3f}  accuracy {t['accuracy']:.3f}   (the domain gap)")
    return "\n".join(lines)
