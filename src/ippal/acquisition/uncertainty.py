"""Uncertainty-based acquisition: BALD mutual information and predictive entropy."""

from __future__ import annotations

import math

import torch

from ippal.acquisition.base import Acquisition
from ippal.learning.inference import Needs, Prediction, entropy


def bald_from_prediction(prediction: Prediction) -> torch.Tensor:
    """Mutual information between labels and weights (Houlsby et al. 2011; the paper's eq. 3).

    ``I = H[mean_t p_t] - mean_t H[p_t]`` per pixel, in nats; >= 0 by Jensen's inequality (clamped
    against rounding) and 0 when all T samples agree.
    """
    if prediction.mean_entropy is None:
        raise ValueError("BALD needs the mean per-sample entropy (predict(..., needs=BALD.needs))")
    return torch.clamp(entropy(prediction.probs) - prediction.mean_entropy, min=0.0)


class BALD(Acquisition):
    """BALD from MC dropout or an ensemble (needs T >= 2 samples)."""

    needs = Needs(mean_entropy=True, min_samples=2)

    def score(self, prediction: Prediction) -> torch.Tensor:
        if prediction.samples < 2:
            raise ValueError(
                "BALD needs a Bayesian prediction with T >= 2 samples (inference.method "
                "mc_dropout or ensemble); got a single deterministic pass"
            )
        return bald_from_prediction(prediction)


class PredictiveEntropy(Acquisition):
    """Entropy of the mean prediction, H[p] <= log K (a deterministic pass suffices)."""

    def score(self, prediction: Prediction) -> torch.Tensor:
        return entropy(prediction.probs)

    def prior_for(self, num_classes: int) -> float:
        """Default: log K, the entropy of a uniform prediction (what an unobserved cell holds)."""
        return math.log(num_classes) if self.unobserved_prior is None else self.unobserved_prior
