"""What the UAV makes of an image: class probabilities, acquisition scores and features."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ippal.acquisition.base import Acquisition
from ippal.core.seeding import derive_seed
from ippal.learning.inference import InferenceConfig, predict
from ippal.learning.models import Checkpoint


@dataclass
class Percept:
    """Per image: probabilities (K, H, W) float32, scores (H, W) float32, features (C, h, w) or None."""

    probs: np.ndarray
    scores: np.ndarray
    features: torch.Tensor | None


class Perception:
    """The network, its predictive distribution and the acquisition function, applied to images."""

    def __init__(self, checkpoint: Checkpoint, inference: InferenceConfig, acquisition: Acquisition, seed: int) -> None:
        self.checkpoint = checkpoint.eval()
        self.inference = inference
        self.acquisition = acquisition
        self.seed = int(seed)
        self.calls = 0

    def observe(self, images: np.ndarray) -> list[Percept]:
        """Percepts of ``images`` (B, H, W, 3) uint8. MC masks are seeded per call (deterministic)."""
        torch.manual_seed(derive_seed(self.seed, "observe", self.calls))
        self.calls += 1
        pred = predict(self.checkpoint.members, images, self.inference, want_features=self.acquisition.needs_features)
        scores = self.acquisition.score(pred).float().numpy()
        probs = pred.probs.float().numpy()
        feats = pred.features
        return [Percept(probs[i], scores[i], None if feats is None else feats[i]) for i in range(len(images))]

    def features(self, images: np.ndarray, batch: int = 64) -> torch.Tensor:
        """Deterministic encoder features (B, C, h, w), for (re)building a novelty database."""
        from ippal.learning.inference import encoder_features, to_input

        device = self.inference.torch_device()
        model = self.checkpoint.members[0].to(device)
        return encoder_features(model, to_input(images, device), batch).cpu()
