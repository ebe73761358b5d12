"""Control acquisition functions that isolate what steers a map-based planner.

The planners maximise ``S / (T + 1)`` per footprint (``ippal.planning.objective``): S sums the mapped
acquisition scores (unobserved cells at the unobserved prior), T the training counts. Two controls
remove the image information from S while keeping everything else:

* :class:`RandomScore` (``acquisition=random``): i.i.d. exponential scores whose mean is the running
  mean of the BALD scores the same network gave in this mission. The scale matches BALD, so the
  unobserved prior (fixed or a quantile of the observed cells) means the same relative to the observed
  scores as it does for BALD; the location carries no information. If BALD-driven planning beats it,
  the gain comes from *where* BALD is high, not from its scale or from spreading out.
* :class:`UniformScore` (``acquisition=uniform``): one constant ``value`` for every pixel, so that only
  T and the unobserved prior steer the planner (pure "avoid trained ground, go to new ground").
"""

from __future__ import annotations

import torch

from ippal.acquisition.base import DEFAULT_PRIOR_QUANTILE, Acquisition
from ippal.acquisition.uncertainty import BALD, bald_from_prediction
from ippal.core.errors import ConfigError
from ippal.learning.inference import Needs, Prediction


class RandomScore(Acquisition):
    """Per-pixel scores drawn i.i.d. from an exponential distribution with BALD's running mean.

    The mean m of a batch is the mean BALD score of every pixel this function scored earlier in the
    mission (:meth:`start_mission` starts the count); the first batch of a mission uses its own BALD
    mean. Scores are ``m * E`` with E ~ Exp(1) i.i.d. per pixel (the maximum-entropy distribution of a
    non-negative score with a given mean), from a generator seeded by :meth:`start_mission`, so a
    mission's scores are fixed by its seed. It needs the inference BALD needs (T >= 2 samples): the
    scale must be the scale of this network's BALD.
    """

    needs = BALD.needs

    def __init__(
        self, unobserved_prior: float | None = None, prior_quantile: float | None = DEFAULT_PRIOR_QUANTILE
    ) -> None:
        super().__init__(unobserved_prior, prior_quantile)
        self.start_mission(0)

    def start_mission(self, seed: int) -> None:
        """Seed the score generator with ``seed`` and forget the BALD scores of earlier missions."""
        self.generator = torch.Generator().manual_seed(int(seed))
        self.bald_sum = 0.0
        """Sum of the BALD scores (nats) of every pixel scored so far in this mission (float64)."""
        self.bald_pixels = 0
        """How many pixels were scored so far in this mission."""

    @property
    def running_mean(self) -> float | None:
        """Mean BALD score of the pixels scored so far in this mission (None before the first batch)."""
        return self.bald_sum / self.bald_pixels if self.bald_pixels else None

    def score(self, prediction: Prediction) -> torch.Tensor:
        """(B, H, W) float32 i.i.d. scores with mean :attr:`running_mean` (before this batch)."""
        if prediction.samples < 2:
            raise ValueError(
                "the random control needs BALD's scale, from a Bayesian prediction with T >= 2 samples "
                "(inference.method mc_dropout or ensemble); got a single deterministic pass"
            )
        bald = bald_from_prediction(prediction)
        batch_sum = float(bald.sum(dtype=torch.float64))
        mean = self.running_mean
        if mean is None:
            mean = batch_sum / max(1, bald.numel())
        draws = torch.empty(bald.shape, dtype=torch.float32).exponential_(1.0, generator=self.generator)
        self.bald_sum += batch_sum
        self.bald_pixels += bald.numel()
        return (draws * mean).to(bald.device)


class UniformScore(Acquisition):
    """The same score ``value`` for every pixel (a single deterministic pass suffices).

    Every observed cell then holds ``value``; S of a footprint is ``value`` times its observed area plus
    the unobserved prior times its unobserved area, so the planner is steered by T and the prior only.
    """

    needs = Needs()

    def __init__(
        self,
        value: float = 0.01,
        unobserved_prior: float | None = None,
        prior_quantile: float | None = DEFAULT_PRIOR_QUANTILE,
    ) -> None:
        super().__init__(unobserved_prior, prior_quantile)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= float(value) < float("inf"):
            raise ConfigError("acquisition.value", value, "a finite score >= 0 (default 0.01, on BALD's scale in nats)")
        self.value = float(value)
        """The constant score, in the acquisition layer's units (default on the scale of BALD, nats)."""

    def score(self, prediction: Prediction) -> torch.Tensor:
        """(B, H, W) float32, all :attr:`value`."""
        probs = prediction.probs
        return torch.full((probs.shape[0], *probs.shape[-2:]), self.value, dtype=torch.float32)
