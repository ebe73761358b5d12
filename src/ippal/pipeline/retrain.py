"""Step ``retrain@i``: train model i + 1 on every image labelled so far, from the pre-trained checkpoint.

Re-training always starts from the pre-trained network (the paper's protocol: no drift, no
catastrophic forgetting), never from the previous iteration's model. Output ``data/models/model_ii/``.

The labelled set's label cost (``meta["cost"]``: human pixels, clicks, pseudo-label pixels) goes into the
checkpoint's ``meta["label_cost"]`` (None for a set written before costs were recorded), where
``evaluate`` reads it (:mod:`ippal.pipeline.label_cost`).
"""

from __future__ import annotations

import logging
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from ippal.config.params import section
from ippal.core.atomic import atomic_output_dir
from ippal.core.imageset import ImageSet
from ippal.core.jsonio import write_json
from ippal.core.seeding import derive_seed
from ippal.learning.models import load_checkpoint
from ippal.learning.training import fit
from ippal.pipeline.common import dropout_rate, network_spec, set_threads, train_config
from ippal.pipeline.label_cost import checked_cost
from ippal.pipeline.layout import Layout
from ippal.tracking.runs import tracked_step

logger = logging.getLogger(__name__)


def run(params: DictConfig, root: Path, iteration: int) -> dict:
    set_threads()
    layout = Layout(root)
    labelled = ImageSet.load(layout.labelled(iteration), require_labels=True)
    val = ImageSet.load(layout.set("val"), require_labels=True)
    classes = labelled.meta["classes"]["names"]
    checkpoint = load_checkpoint(layout.model(0) / "model.pt", network_spec(params), classes)
    cfg = train_config(params, "train")
    seed = derive_seed(int(section(params, "seed")), "retrain", iteration)
    ignore = int(labelled.meta["classes"].get("ignore_index", 255))
    label_cost = checked_cost(labelled.meta.get("cost"), layout.labelled(iteration) / "manifest.json")
    if label_cost is not None and label_cost["images"] is not None and label_cost["images"] != len(labelled):
        logger.warning(
            "%s: its label cost counts %d images but the set holds %d",
            layout.labelled(iteration),
            label_cost["images"],
            len(labelled),
        )
    with tracked_step(
        params,
        root,
        f"retrain@{iteration}",
        {"train": OmegaConf.to_container(section(params, "train")), "labelled_images": len(labelled)},
    ) as (tracker, run_handle):
        lightning_logger = tracker.lightning_logger(run_handle) if tracker and run_handle else None
        result = fit(
            checkpoint,
            labelled,
            val,
            cfg,
            ignore,
            seed,
            dropout_rate(params),
            lightning_logger,
            label=f"retrain@{iteration}",
        )
        checkpoint.meta.update({"stage": f"retrain@{iteration}", "iteration": iteration, "label_cost": label_cost})
        metrics = {"train_images": len(labelled), "steps": result.steps, "val": result.best}
        with atomic_output_dir(layout.model(iteration + 1)) as tmp:
            checkpoint.save(tmp / "model.pt")
            write_json(tmp / "metrics.json", metrics)
            write_json(tmp / "history.json", result.history)
        if run_handle is not None:
            run_handle.log_metrics(
                {"val_best/miou": result.best["miou"], "train_images": len(labelled), "seconds": result.seconds},
                step=iteration,
            )
            if tracker.cfg.log_models:
                run_handle.log_artifact(layout.model(iteration + 1) / "model.pt", "model")
    logger.info(
        f"retrain {iteration}: {len(labelled)} images, {result.steps} steps, {result.seconds:.1f} s, "
        f"best val mIoU {result.best['miou']:.3f} at step {result.best['step']}"
    )
    return metrics
