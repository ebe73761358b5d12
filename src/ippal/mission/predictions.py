"""What the network predicted for each collected image in flight, kept for the labelling step.

Sparse annotators choose the pixels a person is asked to label from these predictions (the most
uncertain pixels, class boundaries), so they must be the predictions the mission made, not a
re-prediction with another model or other MC masks. On disk (``data/missions/mission_ii/predictions/``)::

    classes.npy   (N, H, W) uint8    argmax of the mean class probabilities
    entropy.npy   (N, H, W) float32  predictive entropy of the mean probabilities (nats)
    scores.npy    (N, H, W) float32  the mission's acquisition score (BALD, entropy, novelty, ...)
    meta.json     {"num_classes": K, "layer": <acquisition layer name>}
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ippal.core.errors import DataError
from ippal.core.jsonio import read_json, write_json


def predictive_entropy(probs: np.ndarray) -> np.ndarray:
    """Entropy (nats) over the class axis of probabilities (K, H, W) -> (H, W) float32."""
    p = np.clip(probs.astype(np.float32, copy=False), 1e-12, 1.0)
    return -(p * np.log(p)).sum(axis=0, dtype=np.float32)


@dataclass(frozen=True)
class ImagePrediction:
    """One image: predicted classes (H, W) uint8, entropy and acquisition score (H, W) float32."""

    classes: np.ndarray
    entropy: np.ndarray
    scores: np.ndarray
    num_classes: int


@dataclass
class MissionPredictions:
    """The collected images' predictions, in collection order (see the module docstring)."""

    classes: np.ndarray
    entropy: np.ndarray
    scores: np.ndarray
    num_classes: int
    layer: str

    def __post_init__(self) -> None:
        shapes = {self.classes.shape, self.entropy.shape, self.scores.shape}
        if len(shapes) != 1 or self.classes.ndim != 3:
            raise ValueError(
                f"classes, entropy and scores must share one (N, H, W) shape, got "
                f"{self.classes.shape}, {self.entropy.shape}, {self.scores.shape}"
            )

    def __len__(self) -> int:
        return len(self.classes)

    def __getitem__(self, i: int) -> ImagePrediction:
        return ImagePrediction(self.classes[i], self.entropy[i], self.scores[i], self.num_classes)

    def write_into(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        np.save(folder / "classes.npy", np.ascontiguousarray(self.classes, np.uint8), allow_pickle=False)
        np.save(folder / "entropy.npy", np.ascontiguousarray(self.entropy, np.float32), allow_pickle=False)
        np.save(folder / "scores.npy", np.ascontiguousarray(self.scores, np.float32), allow_pickle=False)
        write_json(folder / "meta.json", {"num_classes": self.num_classes, "layer": self.layer})

    @classmethod
    def load(cls, folder: str | os.PathLike[str]) -> MissionPredictions:
        folder = Path(folder)
        if not (folder / "meta.json").is_file():
            raise DataError(
                folder, "the mission's predictions are missing (a mission flown before they were kept: re-run it)"
            )
        meta = read_json(folder / "meta.json")
        try:
            return cls(
                np.load(folder / "classes.npy", allow_pickle=False),
                np.load(folder / "entropy.npy", allow_pickle=False),
                np.load(folder / "scores.npy", allow_pickle=False),
                int(meta["num_classes"]),
                str(meta["layer"]),
            )
        except (OSError, ValueError, KeyError) as exc:
            raise DataError(folder, f"incomplete or unreadable prediction files ({exc})") from None
