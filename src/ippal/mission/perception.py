"""What the UAV makes of an image: class probabilities, acquisition scores and features."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ippal.acquisition.base import Acquisition
from ippal.core.errors import ConfigError
from ippal.core.seeding import derive_seed
from ippal.learning.inference import InferenceConfig, encoder_features, has_dropout, predict, to_input
from ippal.learning.models import Checkpoint


@dataclass
class Percept:
    """Per image: probabilities (K, H, W) float32, scores (H, W) float32, features (C, h, w) or None."""

    probs: np.ndarray
    scores: np.ndarray
    features: torch.Tensor | None


class Perception:
    """The network, its predictive distribution and the acquisition function, applied to images.

    Construction checks that the inference method can give what the acquisition function declares it
    needs (:meth:`Acquisition.check_inference`) and that MC dropout has dropout to sample, so a
    mismatched configuration stops before the first image (:class:`ConfigError`).
    """

    def __init__(self, checkpoint: Checkpoint, inference: InferenceConfig, acquisition: Acquisition, seed: int) -> None:
        acquisition.check_inference(inference, len(checkpoint.members))
        if inference.method == "mc_dropout" and not has_dropout(checkpoint.members[0]):
            raise ConfigError(
                "inference.method",
                inference.method,
                "a network with dropout for MC dropout (model.dropout > 0), or inference.method 'deterministic'",
            )
        self.checkpoint = checkpoint.eval()
        self.inference = inference
        self.acquisition = acquisition
        self.seed = int(seed)
        self.calls = 0

    def observe(self, images: np.ndarray) -> list[Percept]:
        """Percepts of ``images`` (B, H, W, 3) uint8. MC masks are seeded per call (deterministic).

        ``predict`` computes exactly what the acquisition function needs (``acquisition.needs``):
        features only for functions that read them, per-sample entropies only for those that use them.
        """
        torch.manual_seed(derive_seed(self.seed, "observe", self.calls))
        self.calls += 1
        pred = predict(self.checkpoint.members, images, self.inference, self.acquisition.needs)
        scores = self.acquisition.score(pred).float().numpy()
        probs = pred.probs.float().numpy()
        feats = pred.features
        return [Percept(probs[i], scores[i], None if feats is None else feats[i]) for i in range(len(images))]

    def features(self, images: np.ndarray, batch: int = 64) -> torch.Tensor:
        """Deterministic encoder features (B, C, h, w), for (re)building a feature database."""
        device = self.inference.torch_device()
        model = self.checkpoint.members[0].to(device)
        return encoder_features(model, to_input(images, device), batch).cpu()
