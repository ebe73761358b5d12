"""The acquisition interface: ``score(prediction) -> (B, H, W)`` per-pixel scores, higher = more useful."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import torch

from ippal.learning.inference import Prediction


class Acquisition(ABC):
    """A per-pixel acquisition function.

    Attributes:
        needs_features: whether :meth:`score` reads ``prediction.features``.
        unobserved_prior: the score assumed for map cells never observed (planners use it).
    """

    needs_features: ClassVar[bool] = False
    default_prior: ClassVar[float] = 0.1
    layer: ClassVar[str] = "uncertainty"
    """Name of the terrain-map layer its scores are fused into."""

    def __init__(self, unobserved_prior: float | None = None) -> None:
        self.unobserved_prior = None if unobserved_prior is None else float(unobserved_prior)

    def prior_for(self, num_classes: int) -> float:
        """The configured unobserved-cell score, or this function's default for ``num_classes``."""
        return self.default_prior if self.unobserved_prior is None else self.unobserved_prior

    @abstractmethod
    def score(self, prediction: Prediction) -> torch.Tensor:
        """(B, H, W) float scores at the prediction's image resolution."""

    def refresh(self, **context) -> None:  # noqa: B027 - optional hook
        """Update internal state after re-training (e.g. a feature database); default: nothing."""
