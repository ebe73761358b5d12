"""Lightning's progress bar in ippal's training runs: one bar over the optimiser steps, where enabled."""

from __future__ import annotations

import numpy as np

from ippal.core.imageset import ImageSet
from ippal.core.progress import PROGRESS_ENV
from ippal.learning.models import NetworkSpec, new_checkpoint
from ippal.learning.training import TrainConfig, fit

SPEC = NetworkSpec.from_config({"_target_": "ippal.learning.unet.UNet", "base": 4})
CLASSES = ["a", "b", "c"]


def test_training_bar_counts_optimiser_steps(capfd, monkeypatch):
    """Lightning's progress bar is ours: one bar over max_steps (not per epoch), on stderr if enabled."""
    rng = np.random.default_rng(0)
    images = rng.integers(0, 255, (8, 16, 16, 3), dtype=np.uint8)
    labels = rng.integers(0, len(CLASSES), (8, 16, 16), dtype=np.uint8)
    data = ImageSet(images, labels)
    cfg = TrainConfig(batch_size=4, max_steps=6, val_every_steps=3)
    for enabled in ("1", "0"):
        monkeypatch.setenv(PROGRESS_ENV, enabled)
        checkpoint = new_checkpoint(SPEC, CLASSES, seed=0)
        result = fit(checkpoint, data, data, cfg, 255, seed=0, dropout=0.0, label="bar-test")
        assert result.steps == 6
        out, err = capfd.readouterr()
        if enabled == "1":
            assert "bar-test:" in err and "/6 steps" in err and "Epoch" not in err + out
        else:
            assert "bar-test" not in err + out
