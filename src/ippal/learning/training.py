"""Training with Lightning: cross-entropy with ignore index, AdamW, early stopping on validation mIoU.

Weight decay follows the paper, lambda = (1 - p) / (2 N) (p the dropout rate, N the number of training
images), passed to AdamW as its decoupled decay coefficient (as the authors' code does), unless
``train.weight_decay`` sets a fixed value. The best validation state is kept and returned.

Lightning is imported only here, so stages that do not train start quickly.
"""

from __future__ import annotations

import copy
import logging
import os
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ippal.config.schema import check
from ippal.core.errors import IppalError
from ippal.core.imageset import ImageSet
from ippal.learning.metrics import SegmentationMetrics
from ippal.learning.models import Checkpoint
from ippal.learning.progress import training_progress


class TrainingDiverged(IppalError):
    """The loss became NaN or infinite."""


@dataclass(frozen=True)
class TrainConfig:
    """A training run (config sections ``pretrain.train`` and ``train``)."""

    batch_size: int = 8
    max_steps: int = 300
    val_every_steps: int = 50
    patience: int = 4
    """Validation checks without a better validation mIoU before training stops early."""
    min_steps: int = 0
    lr: float = 2e-3
    lr_schedule: Literal["cosine", "constant"] = "cosine"
    weight_decay: float | None = None
    """None: the paper's (1 - p) / (2 N); a number: that fixed AdamW weight decay."""
    augment: bool = True
    """Random flips and 90-degree rotations of training images (nadir views have no up direction)."""
    class_weighting: Literal["none", "inverse_sqrt"] = "inverse_sqrt"
    """Cross-entropy class weights from the training labels: ``inverse_sqrt`` weighs class c by
    1 / sqrt(frequency_c) (normalised to a mean pixel weight of 1, capped at 10). The paper uses none;
    with a CPU budget of a few hundred steps, small classes (cars) are otherwise never predicted."""
    accelerator: str = "cpu"
    devices: int = 1
    precision: str = "32-true"
    val_batch_size: int = 64

    def __post_init__(self) -> None:
        check(self.batch_size >= 1, self, "batch_size", "a positive batch size")
        check(self.max_steps >= 1, self, "max_steps", "a positive number of optimiser steps")
        check(self.val_every_steps >= 1, self, "val_every_steps", "a positive number of steps")
        check(self.patience >= 1, self, "patience", "at least 1 validation check")
        check(self.lr > 0, self, "lr", "a positive learning rate")
        check(self.weight_decay is None or self.weight_decay >= 0, self, "weight_decay", "null or >= 0")


def class_weights(labels: np.ndarray, num_classes: int, ignore_index: int, mode: str) -> torch.Tensor | None:
    """Per-class loss weights (K,) or None; see :attr:`TrainConfig.class_weighting`."""
    if mode == "none":
        return None
    counts = np.bincount(labels[labels != ignore_index].ravel(), minlength=num_classes)[:num_classes].astype(float)
    freq = counts / max(counts.sum(), 1.0)
    weights = np.where(freq > 0, 1.0 / np.sqrt(np.maximum(freq, 1e-12)), 0.0)
    weights /= max(float((freq * weights).sum()), 1e-12)
    return torch.tensor(np.minimum(weights, 10.0), dtype=torch.float32)


def paper_weight_decay(dropout: float, num_images: int) -> float:
    """lambda = (1 - p) / (2 N) (Gal et al.; the paper's eq. 1)."""
    return (1.0 - dropout) / (2.0 * max(num_images, 1))


@dataclass
class TrainResult:
    checkpoint: Checkpoint
    best: dict[str, Any]
    history: list[dict[str, Any]] = field(default_factory=list)
    steps: int = 0
    seconds: float = 0.0


def _quiet_lightning() -> None:
    """Silence Lightning's start-up banners (GPU/TPU availability, tips); keep warnings and errors."""
    import lightning.pytorch  # noqa: F401 - configures its loggers on import; override them afterwards

    for name in (
        "lightning",
        "lightning.pytorch",
        "lightning.fabric",
        "pytorch_lightning",
        "lightning.pytorch.utilities.rank_zero",
        "lightning.pytorch.accelerators.cuda",
    ):
        logging.getLogger(name).setLevel(logging.WARNING)
    warnings.filterwarnings("ignore", message=".*does not have many workers.*")
    warnings.filterwarnings("ignore", message=".*isinstance\\(treespec, LeafSpec\\).*")
    warnings.filterwarnings("ignore", message=".*LeafSpec.*")
    warnings.filterwarnings("ignore", message=".*litlogger.*")
    os.environ.setdefault("LIGHTNING_DISABLE_TIPS", "1")


def _augment(x: torch.Tensor, y: torch.Tensor, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-sample random horizontal flip and rotation by k * 90 degrees."""
    flips = torch.rand(x.shape[0], generator=gen) < 0.5
    turns = torch.randint(0, 4, (x.shape[0],), generator=gen)
    xs, ys = [], []
    for xi, yi, f, k in zip(x, y, flips.tolist(), turns.tolist(), strict=True):
        if f:
            xi, yi = xi.flip(-1), yi.flip(-1)
        xs.append(torch.rot90(xi, k, (-2, -1)))
        ys.append(torch.rot90(yi, k, (-2, -1)))
    return torch.stack(xs), torch.stack(ys)


def _make_module(
    network: nn.Module,
    num_classes: int,
    ignore_index: int,
    cfg: TrainConfig,
    weight_decay: float,
    seed: int,
    class_names: list[str],
    loss_weights: torch.Tensor | None,
):
    import lightning.pytorch as pl

    class SegmentationModule(pl.LightningModule):
        def __init__(self) -> None:
            super().__init__()
            self.network = network
            self.metrics = SegmentationMetrics(num_classes, ignore_index)
            self.gen = torch.Generator().manual_seed(seed)
            self.register_buffer("loss_weights", loss_weights, persistent=False)

        def forward(self, x):
            return self.network(x)

        def training_step(self, batch, batch_idx):
            x, y = batch
            x = x.permute(0, 3, 1, 2).float().div(255.0)
            y = y.long()
            if cfg.augment:
                x, y = _augment(x, y, self.gen)
            loss = F.cross_entropy(self.network(x), y, weight=self.loss_weights, ignore_index=ignore_index)
            if not torch.isfinite(loss):
                raise TrainingDiverged(
                    f"training loss is {loss.item()} at step {self.global_step} "
                    f"(lr {cfg.lr}); lower train.lr or check the labels"
                )
            self.log("train/loss", loss, on_step=True, on_epoch=False, prog_bar=True, batch_size=x.shape[0])
            return loss

        def on_validation_epoch_start(self):
            self.metrics = SegmentationMetrics(num_classes, ignore_index)

        def validation_step(self, batch, batch_idx):
            x, y = batch
            x = x.permute(0, 3, 1, 2).float().div(255.0)
            probs = torch.softmax(self.network(x), 1)
            self.metrics.update(probs, y)

        def on_validation_epoch_end(self):
            m = self.metrics.compute(class_names)
            self.log_dict(
                {"val/miou": m["miou"], "val/accuracy": m["accuracy"], "val/f1": m["f1"], "val/ece": m["ece"]},
                prog_bar=True,
            )
            self.last_val = m

        def configure_optimizers(self):
            opt = torch.optim.AdamW(self.network.parameters(), lr=cfg.lr, weight_decay=weight_decay)
            if cfg.lr_schedule == "constant":
                return opt
            sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=cfg.max_steps, eta_min=cfg.lr * 0.02)
            return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}

    return SegmentationModule()


def _make_keep_best():
    import lightning.pytorch as pl

    class KeepBest(pl.Callback):
        """Keeps a copy of the network weights at the best validation mIoU, and the history."""

        def __init__(self) -> None:
            self.best_score = -float("inf")
            self.best_state: dict[str, torch.Tensor] | None = None
            self.best_metrics: dict[str, Any] = {}
            self.history: list[dict[str, Any]] = []

        def on_validation_end(self, trainer, pl_module):
            if trainer.sanity_checking:
                return
            m = pl_module.last_val
            score = m["miou"] if np.isfinite(m["miou"]) else -1.0
            self.history.append(
                {
                    "step": int(trainer.global_step),
                    "val_miou": m["miou"],
                    "val_accuracy": m["accuracy"],
                    "val_f1": m["f1"],
                    "val_ece": m["ece"],
                }
            )
            if score > self.best_score:
                self.best_score = score
                self.best_state = copy.deepcopy(pl_module.network.state_dict())
                self.best_metrics = {**m, "step": int(trainer.global_step)}

    return KeepBest()


def fit(
    checkpoint: Checkpoint,
    train_set: ImageSet,
    val_set: ImageSet,
    cfg: TrainConfig,
    ignore_index: int,
    seed: int,
    dropout: float,
    logger: Any = None,
    label: str = "train",
) -> TrainResult:
    """Train every member of ``checkpoint`` (in place) on ``train_set``, selecting on ``val_set``.

    Raises:
        IppalError: empty training or validation set; a NaN/inf loss (:class:`TrainingDiverged`).
    """
    if len(train_set) == 0:
        raise IppalError(f"{label}: the training set is empty; nothing to train on")
    if train_set.labels is None or val_set.labels is None:
        raise IppalError(f"{label}: training and validation sets must be labelled")
    if len(val_set) == 0:
        raise IppalError(f"{label}: the validation set is empty; model selection needs validation images")
    _quiet_lightning()
    import lightning.pytorch as pl
    from lightning.pytorch.callbacks import EarlyStopping

    started = time.perf_counter()
    weight_decay = cfg.weight_decay if cfg.weight_decay is not None else paper_weight_decay(dropout, len(train_set))
    x_train, y_train = torch.from_numpy(train_set.images), torch.from_numpy(train_set.labels)
    x_val, y_val = torch.from_numpy(val_set.images), torch.from_numpy(val_set.labels)
    weights = class_weights(train_set.labels, checkpoint.num_classes, ignore_index, cfg.class_weighting)
    histories, best_all = [], []
    steps = 0
    class_names = list(checkpoint.classes)
    for k, network in enumerate(checkpoint.members):
        member_seed = seed + 7919 * k
        network.train()
        pl.seed_everything(member_seed, workers=True, verbose=False)
        loader_gen = torch.Generator().manual_seed(member_seed)
        train_loader = torch.utils.data.DataLoader(
            torch.utils.data.TensorDataset(x_train, y_train),
            batch_size=cfg.batch_size,
            shuffle=True,
            generator=loader_gen,
            drop_last=len(train_set) > cfg.batch_size,
        )
        val_loader = torch.utils.data.DataLoader(
            torch.utils.data.TensorDataset(x_val, y_val), batch_size=cfg.val_batch_size
        )
        module = _make_module(
            network, checkpoint.num_classes, ignore_index, cfg, weight_decay, member_seed, class_names, weights
        )
        keep = _make_keep_best()
        callbacks = [keep, EarlyStopping(monitor="val/miou", mode="max", patience=cfg.patience, check_finite=False)]
        trainer = pl.Trainer(
            max_steps=cfg.max_steps,
            min_steps=cfg.min_steps,
            val_check_interval=min(cfg.val_every_steps, cfg.max_steps),
            check_val_every_n_epoch=None,
            accelerator=cfg.accelerator,
            devices=cfg.devices,
            precision=cfg.precision,
            logger=logger if logger is not None else False,
            callbacks=[*callbacks, training_progress(label)],
            enable_checkpointing=False,
            enable_model_summary=False,
            num_sanity_val_steps=0,
            enable_progress_bar=True,  # drawn or logged by training_progress (ippal.core.progress decides)
            log_every_n_steps=max(1, min(10, len(train_loader))),
            deterministic=True,
            max_epochs=-1,
        )
        trainer.fit(module, train_loader, val_loader)
        if keep.best_state is None:  # stopped before the first validation (max_steps < val_every_steps)
            trainer.validate(module, val_loader, verbose=False)
            keep.best_state = copy.deepcopy(network.state_dict())
            keep.best_metrics = {**module.last_val, "step": int(trainer.global_step)}
        network.load_state_dict(keep.best_state)
        network.cpu().eval()  # checkpoints live on the CPU; inference moves them to its device
        steps += int(trainer.global_step)
        histories.append(keep.history)
        best_all.append(keep.best_metrics)
    best = dict(best_all[0])
    if len(best_all) > 1:
        best["members"] = [{k: v for k, v in b.items() if not isinstance(v, dict)} for b in best_all]
    checkpoint.meta.update(
        {
            "train_images": len(train_set),
            "weight_decay": weight_decay,
            "seed": seed,
            "best_step": [b["step"] for b in best_all],
        }
    )
    history = histories[0] if len(histories) == 1 else [{"member": i, "history": h} for i, h in enumerate(histories)]
    return TrainResult(checkpoint, best, history, steps, time.perf_counter() - started)
