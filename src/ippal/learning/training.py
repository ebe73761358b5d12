"""Training with Lightning: cross-entropy with ignore index, AdamW, early stopping on validation mIoU.

Weight decay follows the paper, lambda = (1 - p) / (2 N) (p the dropout rate, N the number of training
images), passed to AdamW as its decoupled decay coefficient (as the authors' code does), unless
``train.weight_decay`` sets a fixed value. Lightning's ``ModelCheckpoint`` keeps the weights of the
best validation mIoU (a strictly better check replaces them) in a temporary directory outside the
project; they are loaded back into the network, which is returned.

Lightning is imported only by this module (and tracking); stages that do not train must not import it,
so that they start quickly: :class:`TrainConfig` lives in :mod:`ippal.learning.config` (re-exported here).
"""

from __future__ import annotations

import logging
import os
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import lightning.pytorch as pl
import numpy as np
import torch
import torch.nn.functional as F
from lightning.pytorch.callbacks import EarlyStopping, EMAWeightAveraging, ModelCheckpoint
from torch import nn

from ippal.core.errors import IppalError
from ippal.core.imageset import ImageSet
from ippal.core.seeding import derive_seed
from ippal.learning.config import TrainConfig
from ippal.learning.metrics import SegmentationMetrics
from ippal.learning.models import Checkpoint
from ippal.learning.precision import warn_if_slow
from ippal.learning.progress import training_progress


class TrainingDiverged(IppalError):
    """The loss became NaN or infinite."""


def class_weights(labels: np.ndarray, num_classes: int, ignore_index: int, mode: str) -> torch.Tensor | None:
    """Per-class loss weights (K,) or None; see :attr:`TrainConfig.class_weighting`."""
    if mode == "none":
        return None
    if mode not in ("inverse_sqrt", "inverse"):
        raise ValueError(f"class weighting {mode!r}: expected none, inverse_sqrt or inverse")
    counts = np.bincount(labels[labels != ignore_index].ravel(), minlength=num_classes)[:num_classes].astype(float)
    freq = counts / max(counts.sum(), 1.0)
    positive = np.maximum(freq, 1e-12)
    weights = np.where(freq > 0, 1.0 / (np.sqrt(positive) if mode == "inverse_sqrt" else positive), 0.0)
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
    """Silence Lightning's start-up banners (GPU/TPU availability, tips); keep warnings and errors.

    Lightning configures its loggers on import (at the top of this module); this overrides them.
    """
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


def weighted_cross_entropy(
    logits: torch.Tensor, labels: torch.Tensor, weight: torch.Tensor | None, ignore_index: int
) -> torch.Tensor:
    """``F.cross_entropy(logits, labels, weight, ignore_index)`` (mean over the weights of counted pixels)
    from the per-pixel losses and one sum.

    CUDA's mean-reduced 2-D cross-entropy has no deterministic kernel, and Lightning's
    ``deterministic=True`` makes PyTorch refuse it; this formulation is deterministic everywhere and equals
    it to rounding (``tests/learning/test_training.py``). Logits (B, K, H, W), labels (B, H, W).
    """
    per_pixel = F.cross_entropy(logits, labels, weight=weight, ignore_index=ignore_index, reduction="none")
    valid = labels != ignore_index
    if weight is None:
        counted = valid.sum().to(per_pixel.dtype)
    else:
        counted = weight[labels.masked_fill(~valid, 0)].masked_fill(~valid, 0).sum()
    return per_pixel.sum() / counted


def mixed_cross_entropy(
    logits: torch.Tensor,
    labels: torch.Tensor,
    pseudo: torch.Tensor,
    weight: torch.Tensor | None,
    pseudo_weight: float,
    ignore_index: int,
) -> torch.Tensor:
    """Cross-entropy over human-labelled and pseudo-labelled pixels, the latter weighted ``pseudo_weight``.

    Logits (B, K, H, W); ``labels`` and ``pseudo`` (B, H, W) with ``ignore_index`` where a pixel has no
    label of that kind (a pixel with both counts as human-labelled only). The weighted mean
    ``sum_i a_i w_{y_i} ce_i / sum_i a_i w_{y_i}`` with ``a_i`` 1 for human pixels, ``pseudo_weight``
    for pseudo pixels and ``w`` the class weights: with no pseudo pixels it equals
    :func:`weighted_cross_entropy`.
    """
    human = labels != ignore_index
    use_pseudo = (pseudo != ignore_index) & ~human
    target = torch.where(human, labels, torch.where(use_pseudo, pseudo, torch.full_like(labels, ignore_index)))
    per_pixel = F.cross_entropy(logits, target, ignore_index=ignore_index, reduction="none")
    counted = human | use_pseudo
    pixel_weight = human.to(per_pixel.dtype) + use_pseudo.to(per_pixel.dtype) * float(pseudo_weight)
    if weight is not None:
        pixel_weight = pixel_weight * weight[target.masked_fill(~counted, 0)]
    total = pixel_weight.sum()
    return (per_pixel * pixel_weight).sum() / total.clamp_min(torch.finfo(per_pixel.dtype).tiny)


def _augment(x: torch.Tensor, y: torch.Tensor, gen: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-sample random horizontal flip and rotation by k * 90 degrees (``y`` (B, H, W) or (B, C, H, W))."""
    flips = torch.rand(x.shape[0], generator=gen) < 0.5
    turns = torch.randint(0, 4, (x.shape[0],), generator=gen)
    xs, ys = [], []
    for xi, yi, f, k in zip(x, y, flips.tolist(), turns.tolist(), strict=True):
        if f:
            xi, yi = xi.flip(-1), yi.flip(-1)
        xs.append(torch.rot90(xi, k, (-2, -1)))
        ys.append(torch.rot90(yi, k, (-2, -1)))
    return torch.stack(xs), torch.stack(ys)


class SegmentationModule(pl.LightningModule):
    """Trains ``network`` on (uint8 (B, H, W, 3) image, uint8 (B, H, W) label) batches, or batches with
    a third member, uint8 (B, H, W) pseudo labels, weighted ``cfg.pseudo_label_weight``
    (:func:`mixed_cross_entropy`; class weights come from the human labels).

    Cross-entropy with ``ignore_index`` and optional class weights, random flips and 90-degree
    rotations drawn from a generator seeded with ``augment_seed``, AdamW with a cosine (or constant)
    learning rate; validation computes :class:`SegmentationMetrics` of the deterministic network,
    logs ``val/miou`` (and accuracy, F1, ECE) and keeps the full metrics in :attr:`last_val`.
    """

    def __init__(
        self,
        network: nn.Module,
        num_classes: int,
        ignore_index: int,
        cfg: TrainConfig,
        weight_decay: float,
        class_names: list[str],
        loss_weights: torch.Tensor | None,
        augment_seed: int,
    ) -> None:
        super().__init__()
        self.network = network
        self.num_classes = int(num_classes)
        self.ignore_index = int(ignore_index)
        self.cfg = cfg
        self.weight_decay = float(weight_decay)
        self.class_names = list(class_names)
        self.metrics = SegmentationMetrics(num_classes, ignore_index)
        self.gen = torch.Generator().manual_seed(int(augment_seed))
        self.register_buffer("loss_weights", loss_weights, persistent=False)
        self.last_val: dict[str, Any] = {}

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.network(x)

    def _layout(self, x: torch.Tensor) -> torch.Tensor:
        return x.contiguous(memory_format=torch.channels_last if self.cfg.channels_last else torch.contiguous_format)

    def training_step(self, batch, batch_idx):
        x, y = batch[0], batch[1]
        x = x.permute(0, 3, 1, 2).float().div(255.0)
        y = y.long()
        pseudo = batch[2].long() if len(batch) > 2 else None
        if self.cfg.augment:
            if pseudo is None:
                x, y = _augment(x, y, self.gen)
            else:  # the same flips and turns for both label kinds
                x, both = _augment(x, torch.stack([y, pseudo], 1), self.gen)
                y, pseudo = both[:, 0], both[:, 1]
        x = self._layout(x)
        logits = self.network(x)
        if pseudo is not None:
            loss = mixed_cross_entropy(
                logits, y, pseudo, self.loss_weights, self.cfg.pseudo_label_weight, self.ignore_index
            )
        elif self.cfg.accelerator == "cpu":  # the fused kernel; bit-identical to earlier results on CPU
            loss = F.cross_entropy(logits, y, weight=self.loss_weights, ignore_index=self.ignore_index)
        else:
            loss = weighted_cross_entropy(logits, y, self.loss_weights, self.ignore_index)
        if not torch.isfinite(loss):
            raise TrainingDiverged(
                f"training loss is {loss.item()} at step {self.global_step} "
                f"(lr {self.cfg.lr}); lower train.lr or check the labels"
            )
        self.log("train/loss", loss, on_step=True, on_epoch=False, prog_bar=True, batch_size=x.shape[0])
        return loss

    def on_validation_epoch_start(self) -> None:
        self.metrics = SegmentationMetrics(self.num_classes, self.ignore_index)

    def validation_step(self, batch, batch_idx) -> None:
        x, y = batch
        x = self._layout(x.permute(0, 3, 1, 2).float().div(255.0))
        probs = torch.softmax(self.network(x).float(), 1)
        self.metrics.update(probs, y)

    def on_validation_epoch_end(self) -> None:
        m = self.metrics.compute(self.class_names)
        # float64 tensors: ModelCheckpoint and EarlyStopping compare the exact mIoU, not a float32 rounding.
        self.log_dict(
            {f"val/{k}": torch.tensor(float(m[k]), dtype=torch.float64) for k in ("miou", "accuracy", "f1", "ece")},
            prog_bar=True,
        )
        self.last_val = m

    def configure_optimizers(self):
        cfg = self.cfg
        opt = torch.optim.AdamW(self.network.parameters(), lr=cfg.lr, weight_decay=self.weight_decay)
        if cfg.lr_schedule == "constant":
            return opt
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=cfg.max_steps, eta_min=cfg.lr * 0.02)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}


class ValidationHistory(pl.Callback):
    """The full validation metrics of every check while fitting, with the global step of each."""

    def __init__(self) -> None:
        self.records: list[dict[str, Any]] = []

    def on_validation_end(self, trainer: pl.Trainer, pl_module: SegmentationModule) -> None:
        if trainer.sanity_checking:
            return
        self.records.append({**pl_module.last_val, "step": int(trainer.global_step)})

    def at_step(self, step: int) -> dict[str, Any]:
        """The metrics of the (first) check at ``step``."""
        return next(r for r in self.records if r["step"] == step)

    def summary(self) -> list[dict[str, Any]]:
        """What ``history.json`` keeps per check: step and validation mIoU, accuracy, F1, ECE."""
        return [
            {"step": r["step"], **{f"val_{k}": r[k] for k in ("miou", "accuracy", "f1", "ece")}} for r in self.records
        ]


def _val_check_interval(cfg: TrainConfig) -> int:
    """Steps between validation checks; at most ``max_steps``, so that every run validates at least once."""
    return min(cfg.val_every_steps, cfg.max_steps)


def _load_best(module: SegmentationModule, best: ModelCheckpoint) -> int | None:
    """Load the weights ``best`` kept into ``module``; return their global step (None: none kept)."""
    if not best.best_model_path:
        return None
    state = torch.load(best.best_model_path, map_location="cpu", weights_only=True)
    module.load_state_dict(state["state_dict"])
    return int(state["global_step"])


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
    if cfg.accelerator == "cpu":
        warn_if_slow(cfg.precision, "cpu", f"{label}: precision")
    started = time.perf_counter()
    weight_decay = cfg.weight_decay if cfg.weight_decay is not None else paper_weight_decay(dropout, len(train_set))
    x_train, y_train = torch.from_numpy(train_set.images), torch.from_numpy(train_set.labels)
    train_tensors = [x_train, y_train]
    if train_set.pseudo_labels is not None and cfg.pseudo_label_weight > 0:
        train_tensors.append(torch.from_numpy(train_set.pseudo_labels))
    x_val, y_val = torch.from_numpy(val_set.images), torch.from_numpy(val_set.labels)
    weights = class_weights(train_set.labels, checkpoint.num_classes, ignore_index, cfg.class_weighting)
    histories, best_all = [], []
    steps = 0
    class_names = list(checkpoint.classes)
    for k, network in enumerate(checkpoint.members):
        network.train()
        if cfg.channels_last:
            network.to(memory_format=torch.channels_last)
        # Lightning's seed_everything (Python, NumPy, torch: dropout masks) takes 32-bit seeds.
        pl.seed_everything(derive_seed(seed, "member", k, bits=32), workers=True, verbose=False)
        loader_gen = torch.Generator().manual_seed(derive_seed(seed, "member", k, "shuffle"))
        train_loader = torch.utils.data.DataLoader(
            torch.utils.data.TensorDataset(*train_tensors),
            batch_size=cfg.batch_size,
            shuffle=True,
            generator=loader_gen,
            drop_last=len(train_set) > cfg.batch_size,
        )
        val_loader = torch.utils.data.DataLoader(
            torch.utils.data.TensorDataset(x_val, y_val), batch_size=cfg.val_batch_size
        )
        module = SegmentationModule(
            network,
            checkpoint.num_classes,
            ignore_index,
            cfg,
            weight_decay,
            class_names,
            weights,
            derive_seed(seed, "member", k, "augment"),
        )
        history = ValidationHistory()
        with tempfile.TemporaryDirectory(prefix="ippal-best-") as best_dir:
            # Outside the project (DVC outputs must not see it); removed with the member's fit.
            # With weight averaging the averaged weights (those validated) reach the checkpoint only through
            # the callbacks' on_save_checkpoint, which Lightning skips for weights-only checkpoints.
            best_ckpt = ModelCheckpoint(
                dirpath=best_dir,
                monitor="val/miou",
                mode="max",
                save_top_k=1,
                save_weights_only=cfg.ema_decay is None,
            )
            callbacks: list[pl.Callback] = [history]
            if cfg.ema_decay is not None:
                callbacks.append(EMAWeightAveraging(decay=cfg.ema_decay))
            if cfg.selection == "best_val":
                callbacks += [
                    best_ckpt,
                    EarlyStopping(monitor="val/miou", mode="max", patience=cfg.patience, check_finite=False),
                ]
            trainer = pl.Trainer(
                max_steps=cfg.max_steps,
                min_steps=cfg.min_steps,
                val_check_interval=_val_check_interval(cfg),
                check_val_every_n_epoch=None,
                accelerator=cfg.accelerator,
                devices=cfg.devices,
                precision=cfg.precision,
                logger=logger if logger is not None else False,
                callbacks=[*callbacks, training_progress(label)],
                enable_checkpointing=cfg.selection == "best_val",
                enable_model_summary=False,
                num_sanity_val_steps=0,
                enable_progress_bar=True,  # drawn or logged by training_progress (ippal.core.progress decides)
                log_every_n_steps=max(1, min(10, len(train_loader))),
                deterministic=True,
                max_epochs=-1,
            )
            trainer.fit(module, train_loader, val_loader)
            best_step = _load_best(module, best_ckpt) if cfg.selection == "best_val" else None
            if best_step is None:  # the final weights (selection "last", or no check ran while fitting)
                if not any(r["step"] == trainer.global_step for r in history.records):
                    trainer.validate(module, val_loader, verbose=False)
                best_step = int(trainer.global_step)
        # Checkpoints live on the CPU in the standard layout; inference moves them to its device and layout.
        network.cpu().to(memory_format=torch.contiguous_format).eval()
        steps += int(trainer.global_step)
        histories.append(history.summary())
        best_all.append(history.at_step(best_step))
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
