"""The multi-layer terrain map of the paper (section III-B) and its fusion rules.

Layers on a :class:`~ippal.mapping.grid.Grid` of H x W cells:

* ``logodds`` (K, H, W) float32: an independent binary occupancy filter per class with uniform
  prior p0 = 1/K: ``l <- l + logit(p) - logit(p0)`` (eq. 4).
* ``means[name]`` (H, W) float32: maximum-likelihood running mean of an acquisition score over the
  hits, ``mu <- mu + (z - mu) / H`` (eq. 5); 0 where never observed.
* ``hits`` H (H, W) int32: how often a cell was observed (mapped images, training or not).
* ``train_counts`` T (H, W) int32: how often a cell lies in a *training* image.

A prediction at image resolution is resampled onto the footprint's cells (area averaging when the
cells are coarser than the image pixels, bilinear otherwise), so every cell gets exactly one update
per image: no duplicate-index updates dropped, no holes (unlike the upstream mapper).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ippal.core.atomic import atomic_output_dir
from ippal.core.errors import DataError
from ippal.core.jsonio import read_json, write_json
from ippal.mapping.grid import CellRect, Grid

PROB_CLIP = 1e-4


def logit(p: np.ndarray | float) -> np.ndarray | float:
    return np.log(p) - np.log1p(-p)


def resample_to_cells(values: np.ndarray, rect: CellRect) -> np.ndarray:
    """Resample ``(h, w)`` or ``(C, h, w)`` image-resolution values to the rectangle's (height, width)."""
    size = (rect.width, rect.height)
    if values.ndim == 2:
        if values.shape == (rect.height, rect.width):
            return values.astype(np.float32, copy=False)
        shrink = rect.width < values.shape[1] or rect.height < values.shape[0]
        return cv2.resize(
            values.astype(np.float32, copy=False), size, interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR
        )
    return np.stack([resample_to_cells(v, rect) for v in values])


@dataclass
class Observation:
    """One image's contribution: its cells, class probabilities (K, h, w), per-pixel scores (h, w)."""

    rect: CellRect
    probs: np.ndarray
    scores: Mapping[str, np.ndarray]
    training: bool


class TerrainMap:
    """Semantic, acquisition, hit and training-count layers over a grid."""

    def __init__(self, grid: Grid, num_classes: int, score_names: tuple[str, ...] = ("uncertainty",)) -> None:
        self.grid = grid
        self.num_classes = int(num_classes)
        self.prior_logodds = float(logit(1.0 / num_classes))
        self.logodds = np.full((num_classes, *grid.shape), self.prior_logodds, np.float32)
        self.means = {name: np.zeros(grid.shape, np.float32) for name in score_names}
        self.hits = np.zeros(grid.shape, np.int32)
        self.train_counts = np.zeros(grid.shape, np.int32)
        self.updates: list[CellRect] = []
        """Every rectangle changed so far, in order (consumers keep their own position in the log)."""

    def fuse(self, obs: Observation) -> None:
        """Fuse one observation (eqs. 4 and 5); ``obs.training`` also counts its cells in T."""
        rect = obs.rect
        if rect.width == 0 or rect.height == 0:
            return
        rows, cols = rect.slices
        self.updates.append(rect)
        probs = np.clip(resample_to_cells(obs.probs, rect), PROB_CLIP, 1.0 - PROB_CLIP)
        self.logodds[:, rows, cols] += logit(probs) - self.prior_logodds
        self.hits[rows, cols] += 1
        hits = self.hits[rows, cols].astype(np.float32)
        for name, values in obs.scores.items():
            if name not in self.means:
                raise KeyError(f"map has no layer '{name}' (layers: {sorted(self.means)})")
            z = resample_to_cells(values, rect)
            mean = self.means[name][rows, cols]
            mean += (z - mean) / hits
        if obs.training:
            self.train_counts[rows, cols] += 1

    def count_training(self, rect: CellRect) -> None:
        """Count a training image in T without fusing a prediction (maps without an informed prior)."""
        rows, cols = rect.slices
        self.train_counts[rows, cols] += 1
        self.updates.append(rect)

    # -------------------------------------------------------------- derived layers
    def probabilities(self) -> np.ndarray:
        """(K, H, W) per-class posterior p(class c present) = sigmoid(l_c) (not normalised over c)."""
        return 1.0 / (1.0 + np.exp(-self.logodds))

    def semantics(self) -> np.ndarray:
        """(H, W) most probable class per cell (uniform prior: class 0 where never observed)."""
        return np.argmax(self.logodds, axis=0).astype(np.uint8)

    def score_layer(self, name: str, unobserved: float) -> np.ndarray:
        """The acquisition layer with ``unobserved`` in cells never observed (what planners maximise)."""
        return np.where(self.hits > 0, self.means[name], np.float32(unobserved)).astype(np.float32)

    # -------------------------------------------------------------- persistence
    def save(self, folder: str | os.PathLike[str], store_dtype: str = "float16") -> None:
        with atomic_output_dir(folder) as tmp:
            self.write_into(tmp, store_dtype)

    def write_into(self, folder: Path, store_dtype: str = "float16") -> None:
        folder.mkdir(parents=True, exist_ok=True)
        np.save(folder / "logodds.npy", self.logodds.astype(store_dtype))
        for name, layer in self.means.items():
            np.save(folder / f"{name}.npy", layer)
        np.save(folder / "hits.npy", self.hits.astype(np.uint16 if self.hits.max(initial=0) < 65535 else np.int32))
        np.save(
            folder / "train_counts.npy",
            self.train_counts.astype(np.uint16 if self.train_counts.max(initial=0) < 65535 else np.int32),
        )
        write_json(
            folder / "meta.json",
            {
                "cell_m": self.grid.cell_m,
                "width": self.grid.width,
                "height": self.grid.height,
                "num_classes": self.num_classes,
                "layers": sorted(self.means),
            },
        )

    @classmethod
    def load(cls, folder: str | os.PathLike[str]) -> TerrainMap:
        folder = Path(folder)
        meta = read_json(folder / "meta.json")
        grid = Grid(float(meta["cell_m"]), int(meta["width"]), int(meta["height"]))
        tmap = cls(grid, int(meta["num_classes"]), tuple(meta["layers"]))
        try:
            tmap.logodds = np.load(folder / "logodds.npy").astype(np.float32)
            tmap.hits = np.load(folder / "hits.npy").astype(np.int32)
            tmap.train_counts = np.load(folder / "train_counts.npy").astype(np.int32)
            for name in meta["layers"]:
                tmap.means[name] = np.load(folder / f"{name}.npy").astype(np.float32)
        except (OSError, ValueError) as exc:
            raise DataError(folder, f"incomplete or unreadable map files ({exc})") from None
        return tmap
