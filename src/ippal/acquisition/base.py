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

    def __init__(self, unobserved_prior: float = 0.1) -> None:
        self.unobserved_prior = float(unobserved_prior)

    @abstractmethod
    def score(self, prediction: Prediction) -> torch.Tensor:
        """(B, H, W) float scores at the prediction's image resolution."""

    def refresh(self, **context) -> None:  # noqa: B027 - optional hook
        """Update internal state after re-training (e.g. a feature database); default: nothing."""
