"""The ``evaluation`` section: read by the evaluate stage and, for the acquisition signal, by the mission stage.

A module of its own so that the mission stage reads it without importing the evaluate step (and its
plotting), and the stages that read neither (pretrain, retrain) do not depend on it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ippal.config.schema import check
from ippal.learning.config import InferenceConfig


@dataclass(frozen=True)
class EvaluationConfig:
    """The ``evaluation`` section."""

    inference: InferenceConfig | None = None
    """How the test set is predicted: null means the experiment's ``inference``; or e.g.
    ``{method: deterministic}``."""
    ece_bins: int = 20
    """Confidence bins of the expected calibration error."""
    signal_images: int = 64
    """The first N test images on which each mission measures the signal of its acquisition score (AUROC
    for misclassified pixels, ECE) with its own model and inference; 0: not measured on the test set."""
    cost_axis: Literal["images", "pixels"] = "images"
    """The label cost on the x axis of ``plots/active_learning.png`` and ``plots/per_class_iou.png``: labelled
    images, or pixels a person (or the oracle) labelled (``pixels`` needs every model trained on a labelled set
    that records its cost; MLflow then also gets ``test_by_pixels/...`` at step = human pixels)."""

    def __post_init__(self) -> None:
        check(self.ece_bins >= 2, self, "ece_bins", "at least 2 bins")
        check(self.signal_images >= 0, self, "signal_images", "a number of test images >= 0")
