"""Lightning's progress bar for ippal's training runs: optimiser steps of ``max_steps``, not epochs.

Lightning's default bars (Rich when installed, else tqdm) count batches per epoch, which at the
default sizes is a new bar every few batches ("Epoch 57/-2 3/3"), and draw nothing when disabled.
:func:`training_progress` returns a :class:`~lightning.pytorch.callbacks.ProgressBar` that shows one
:class:`~ippal.core.progress.Progress` over the run's steps with the training loss and the last
validation mIoU, drawn where :func:`~ippal.core.progress.progress_enabled` says, and logging a line
every minute of training either way. Lightning is imported only when it is called.
"""

from __future__ import annotations

import logging
import math
from typing import Any

from ippal.core.progress import HEARTBEAT_S, Progress

logger = logging.getLogger(__name__)


def _number(value: Any) -> float | None:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def training_progress(label: str, every_s: float | None = HEARTBEAT_S, enabled: bool | None = None) -> Any:
    """A Lightning progress-bar callback labelled ``label`` (pass with ``enable_progress_bar=True``)."""
    from lightning.pytorch.callbacks.progress import ProgressBar

    def line(done: float, total: float, postfix: dict[str, Any]) -> str:
        items = "".join(f", {k} {v}" for k, v in postfix.items())
        return f"{label}: step {done:.0f} of {total:.0f}{items}"

    class StepProgressBar(ProgressBar):
        def __init__(self) -> None:
            super().__init__()
            self._active = True
            self._progress: Progress | None = None

        def disable(self) -> None:
            self._active = False

        def enable(self) -> None:
            self._active = True

        def _postfix(self, trainer: Any) -> dict[str, str]:
            metrics = trainer.progress_bar_metrics
            out = {}
            loss, miou = _number(metrics.get("train/loss")), _number(metrics.get("val/miou"))
            if loss is not None:
                out["loss"] = f"{loss:.3f}"
            if miou is not None:
                out["val mIoU"] = f"{miou:.3f}"
            return out

        def on_train_start(self, trainer: Any, pl_module: Any) -> None:
            if self._active:
                total = max(int(trainer.max_steps), 1)  # TrainConfig always sets max_steps
                self._progress = Progress(total, label, logger, "steps", every_s, enabled, line=line).__enter__()

        def on_train_batch_end(self, trainer: Any, pl_module: Any, outputs: Any, batch: Any, batch_idx: int) -> None:
            if self._progress is not None:
                self._progress.update(trainer.global_step, **self._postfix(trainer))

        def on_validation_end(self, trainer: Any, pl_module: Any) -> None:
            if self._progress is not None and not trainer.sanity_checking:
                self._progress.update(trainer.global_step, **self._postfix(trainer))

        def on_train_end(self, trainer: Any, pl_module: Any) -> None:
            self._close()

        def on_exception(self, trainer: Any, pl_module: Any, exception: BaseException) -> None:
            self._close()

        def _close(self) -> None:
            if self._progress is not None:
                self._progress.close()
                self._progress = None

    return StepProgressBar()
