"""The ``train`` and ``inference`` config sections, apart from the code that trains and predicts.

The experiment schema (:mod:`ippal.schema`), which Hydra's plugin scan imports at every composition
(``ippal compose``, sweeps, DVC's ``-S``), reads these classes; :mod:`ippal.learning.training` imports
Lightning (about 4 s of CPU at each start, plus 1.5 s for torch), so they live here, importing neither.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

from ippal.config.schema import check

if TYPE_CHECKING:
    import torch

Method = Literal["deterministic", "mc_dropout", "ensemble"]
Precision = Literal["32-true", "bf16-mixed"]

LIGHTNING_PRECISIONS = ("32-true", "bf16-mixed", "16-mixed", "bf16-true", "16-true", "64-true")
"""Lightning's precision names that the training code supports (``Trainer(precision=...)``)."""


@dataclass(frozen=True)
class TrainConfig:
    """A training run (config sections ``pretrain.train`` and ``train``).

    The defaults are those of re-training after each mission (``train``); pre-training's differ
    (see ``ippal.schema.PretrainConfig``).
    """

    batch_size: int = 8
    max_steps: int = 300
    """Optimiser steps at most (a fixed budget instead of "until convergence")."""
    val_every_steps: int = 50
    patience: int = 3
    """Validation checks without a better validation mIoU before training stops early."""
    min_steps: int = 0
    lr: float = 3e-3
    lr_schedule: Literal["cosine", "constant"] = "cosine"
    weight_decay: float | None = None
    """None: the paper's (1 - p) / (2 N); a number: that fixed AdamW weight decay."""
    augment: bool = True
    """Random flips and 90-degree rotations of training images (nadir views have no up direction)."""
    class_weighting: Literal["none", "inverse_sqrt", "inverse"] = "inverse_sqrt"
    """Cross-entropy class weights from the training labels: ``inverse_sqrt`` weighs class c by
    1 / sqrt(frequency_c), ``inverse`` by 1 / frequency_c (both normalised to a mean pixel weight of 1,
    then capped at 10). The paper uses none; with a CPU budget of a few hundred steps, small classes
    (cars) are otherwise never predicted."""
    accelerator: str = "cpu"
    """Lightning accelerator: cpu, gpu, auto."""
    devices: int = 1
    precision: str = "32-true"
    """Lightning precision: 32-true, bf16-mixed (CPUs with AVX-512-BF16/AMX, GPUs), 16-mixed (GPU)."""
    channels_last: bool = False
    """Train in channels-last memory layout (NHWC; oneDNN convolves it faster on CPU). Checkpoints are
    saved in the standard layout either way; results differ in the last bits of float32."""
    val_batch_size: int = 64
    selection: Literal["best_val", "last"] = "last"
    """Which weights a fit keeps: ``last`` (re-training's default), the weights at ``max_steps`` (no early
    stopping; the cosine schedule has annealed the learning rate by then); ``best_val`` (pre-training's),
    those of the validation check with the best mIoU, training stopping early after ``patience`` checks
    without a better one. Picking the best of a few noisy checks adds the checks' noise to the model: over
    5 seeds x 5 labelled sets the test mIoU of re-training one set spread with sd 0.018 (best_val) and
    0.014 (last) (docs/learning.md, "Re-training spread")."""
    ema_decay: float | None = 0.98
    """A number in (0, 1) (re-training's default 0.98, about the last 50 steps): validate and keep an
    exponential moving average of the weights (decay per optimiser step) instead of the raw weights
    (Lightning's EMAWeightAveraging); None (pre-training's): the raw weights. With ``last`` it lowered the
    re-training spread further (docs/learning.md). The average starts at the initial weights, which keep a
    share decay^max_steps (0.98^300 = 0.2 %): a run of far fewer than 1 / (1 - decay) steps needs a lower decay."""
    pseudo_label_weight: float = 1.0
    """Loss weight of a pseudo-labelled pixel relative to a human-labelled one (training sets with pseudo
    labels, ``labelling.pseudo_labels``): the loss is the weighted mean over both kinds of pixel."""

    def __post_init__(self) -> None:
        check(self.batch_size >= 1, self, "batch_size", "a positive batch size")
        check(self.max_steps >= 1, self, "max_steps", "a positive number of optimiser steps")
        check(self.val_every_steps >= 1, self, "val_every_steps", "a positive number of steps")
        check(self.patience >= 1, self, "patience", "at least 1 validation check")
        check(self.lr > 0, self, "lr", "a positive learning rate")
        check(self.precision in LIGHTNING_PRECISIONS, self, "precision", f"one of {', '.join(LIGHTNING_PRECISIONS)}")
        check(self.weight_decay is None or self.weight_decay >= 0, self, "weight_decay", "null or >= 0")
        check(self.ema_decay is None or 0 < self.ema_decay < 1, self, "ema_decay", "null or a decay in (0, 1)")
        check(self.pseudo_label_weight >= 0, self, "pseudo_label_weight", "a loss weight >= 0")


@dataclass(frozen=True)
class InferenceConfig:
    """The ``inference`` section: how predictive distributions are formed."""

    method: Method = "mc_dropout"
    samples: int = 8
    """T for MC dropout (an ensemble uses all of its members)."""
    chunk_size: int = 64
    """Images x samples per forward batch; bounds memory at paper scale."""
    device: str = "cpu"
    """cpu, cuda, cuda:1, ... or auto (cuda when available)."""
    precision: Precision = "32-true"
    """``32-true``: float32 throughout; ``bf16-mixed``: convolutions under bfloat16 autocast (fast on CPUs
    with AVX-512-BF16/AMX and on GPUs), softmax and statistics in float32. Changes results (rounding)."""
    channels_last: bool = False
    """Run the network in channels-last memory layout (NHWC), which oneDNN convolves about twice as fast
    on CPU. The same arithmetic in another order: results differ in the last bits of float32."""

    def __post_init__(self) -> None:
        check(
            self.method != "mc_dropout" or self.samples >= 2,
            self,
            "samples",
            "T >= 2 samples for MC dropout (use method 'deterministic' for a single pass)",
        )
        check(self.chunk_size >= 1, self, "chunk_size", "a positive batch size")
        check(
            self.device == "auto" or self.device.split(":")[0] in ("cpu", "cuda", "mps"),
            self,
            "device",
            "cpu, cuda[:index], mps or auto",
        )

    def torch_device(self) -> torch.device:
        import torch

        if self.device == "auto":
            return torch.device("cuda" if torch.cuda.is_available() else "cpu")
        return torch.device(self.device)
