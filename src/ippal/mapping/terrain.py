"""The multi-layer terrain map of the paper (section III-B) and its fusion rules.

Layers on a :class:`~ippal.mapping.grid.Grid` of H x W cells:

* ``logodds`` (K, H, W) float32 (or float16), stored as lazily allocated tiles
  (:class:`~ippal.mapping.tiles.TiledLayers`): an independent binary occupancy filter per class with
  uniform prior p0 = 1/K: ``l <- l + logit(p) - logit(p0)`` (eq. 4); never-touched tiles hold l0.
* ``means[name]`` (H, W) float32: maximum-likelihood running mean of an acquisition score over the
  hits, ``mu <- mu + (z - mu) / H`` (eq. 5); 0 where never observed.
* ``hits`` H (H, W) uint8 (promoted to uint16 / uint32 when needed): how often a cell was observed
  (mapped images, training or not).
* ``train_counts`` T (H, W), same dtypes: how often a cell lies in a *training* image.

A prediction at image resolution is resampled onto the footprint's cells (area averaging when the
cells are coarser than the image pixels, bilinear otherwise), so every cell gets exactly one update
per image: no duplicate-index updates dropped, no holes (unlike the upstream mapper).
"""

from __future__ import annotations

import math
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
from ippal.mapping.tiles import TILE_CELLS, TiledLayers

PROB_CLIP = 1e-4
COUNT_DTYPES = (np.dtype(np.uint8), np.dtype(np.uint16), np.dtype(np.uint32))
"""Count layers start at the first dtype and are promoted to the next before a cell would overflow."""
BAND_VALUES = 2**17
"""Prediction values (all classes) converted to log-odds at a time: 512 KiB of float32 stays in L2."""


def logit(p: np.ndarray | float) -> np.ndarray | float:
    return np.log(p) - np.log1p(-p)


def resample_to_cells(values: np.ndarray, rect: CellRect) -> np.ndarray:
    """Resample ``(h, w)`` or ``(C, h, w)`` image-resolution values to the rectangle's (height, width).

    Values already at the rectangle's shape are returned as float32 without a copy where possible.
    """
    size = (rect.width, rect.height)
    if values.shape[-2:] == (rect.height, rect.width):
        return values.astype(np.float32, copy=False)
    if values.ndim == 2:
        shrink = rect.width < values.shape[1] or rect.height < values.shape[0]
        return cv2.resize(
            values.astype(np.float32, copy=False), size, interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR
        )
    return np.stack([resample_to_cells(v, rect) for v in values])


def increment_counts(layer: np.ndarray, rect: CellRect) -> np.ndarray:
    """``layer[rect] += 1``, first promoting ``layer`` along :data:`COUNT_DTYPES` if a cell under ``rect``
    holds its dtype's maximum; returns the (possibly new) layer."""
    view = layer[rect.slices]
    if view.size and int(view.max()) >= np.iinfo(layer.dtype).max:
        wider = [d for d in COUNT_DTYPES if d.itemsize > layer.dtype.itemsize]
        if not wider:
            raise OverflowError(f"a cell of {rect} was counted {np.iinfo(layer.dtype).max} times")
        layer = layer.astype(wider[0])
        view = layer[rect.slices]
    view += 1
    return layer


def compact_counts(values: np.ndarray) -> np.ndarray:
    """Counts (any integer dtype, >= 0) in the narrowest of :data:`COUNT_DTYPES` that holds them."""
    top = int(values.max(initial=0))
    if int(values.min(initial=0)) < 0:
        raise ValueError(f"counts must be >= 0, got a minimum of {int(values.min())}")
    for dtype in COUNT_DTYPES:
        if top < np.iinfo(dtype).max:
            return values.astype(dtype)
    raise OverflowError(f"a count of {top} does not fit {COUNT_DTYPES[-1]}")


@dataclass
class Observation:
    """One image's contribution: its cells, class probabilities (K, h, w), per-pixel scores (h, w)."""

    rect: CellRect
    probs: np.ndarray
    scores: Mapping[str, np.ndarray]
    training: bool


class TerrainMap:
    """Semantic, acquisition, hit and training-count layers over a grid.

    ``logodds`` is a :class:`~ippal.mapping.tiles.TiledLayers` (index it like a (K, H, W) array, or
    ``np.asarray`` it): tiles are allocated where images were fused, so its memory follows the
    observed area. ``logodds_dtype`` float16 halves it again, at an accumulated rounding error
    measured in docs/benchmarks.md (float32, the default, gives the same values as a dense float32
    map). ``hits`` and ``train_counts`` are dense uint8 layers promoted to uint16 / uint32 before a
    count would overflow (re-read the attributes after fusing: promotion replaces the arrays).
    """

    def __init__(
        self,
        grid: Grid,
        num_classes: int,
        score_names: tuple[str, ...] = ("uncertainty",),
        logodds_dtype: str = "float32",
        tile_cells: int = TILE_CELLS,
    ) -> None:
        if logodds_dtype not in ("float32", "float16"):
            raise ValueError(f"logodds_dtype must be float32 or float16, got {logodds_dtype!r}")
        self.grid = grid
        self.num_classes = int(num_classes)
        self.prior_logodds = float(logit(1.0 / num_classes))
        self.logodds = TiledLayers(num_classes, grid.shape, self.prior_logodds, logodds_dtype, tile_cells)
        self.means = {name: np.zeros(grid.shape, np.float32) for name in score_names}
        self.hits = np.zeros(grid.shape, COUNT_DTYPES[0])
        self.train_counts = np.zeros(grid.shape, COUNT_DTYPES[0])
        self.updates: list[CellRect] = []
        """Every rectangle changed so far, in order (consumers keep their own position in the log)."""
        self._scratch: dict[int, np.ndarray] = {}

    def _buffer(self, slot: int, shape: tuple[int, ...]) -> np.ndarray:
        """A contiguous float32 scratch array of ``shape``, reused across images (fresh temporaries of
        a few MiB per image cost page faults); ``slot`` tells simultaneous buffers apart."""
        size = math.prod(shape)
        flat = self._scratch.get(slot)
        if flat is None or flat.size < size:
            flat = self._scratch[slot] = np.empty(size, np.float32)
        return flat[:size].reshape(shape)

    def fuse(self, obs: Observation) -> None:
        """Fuse one observation (eqs. 4 and 5); ``obs.training`` also counts its cells in T."""
        rect = obs.rect
        if rect.width == 0 or rect.height == 0:
            return
        for name in obs.scores:
            if name not in self.means:
                raise KeyError(f"map has no layer '{name}' (layers: {sorted(self.means)})")
        rows, cols = rect.slices
        self.updates.append(rect)
        self._fuse_logodds(rect, resample_to_cells(obs.probs, rect))
        self.hits = increment_counts(self.hits, rect)
        hits = self.hits[rows, cols].astype(np.float32)
        delta = self._buffer(0, hits.shape)
        for name, values in obs.scores.items():
            z = resample_to_cells(values, rect)
            mean = self.means[name][rows, cols]
            np.subtract(z, mean, out=delta)
            np.divide(delta, hits, out=delta)
            np.add(mean, delta, out=mean)
        if obs.training:
            self.train_counts = increment_counts(self.train_counts, rect)

    def _fuse_logodds(self, rect: CellRect, probs: np.ndarray) -> None:
        """``l += logit(clip(p)) - l0`` in bands of rows that end at tile boundaries (probs (K, h, w))."""
        k, h, w = probs.shape
        if (k, h, w) != (self.num_classes, rect.height, rect.width):
            raise ValueError(f"probabilities of shape {probs.shape} for {rect} and {self.num_classes} classes")
        if not probs.flags.c_contiguous:  # e.g. a transposed (h, w, K) prediction: one copy, then fast reads
            probs = np.ascontiguousarray(probs)
        lo, hi, prior = np.float32(PROB_CLIP), np.float32(1.0 - PROB_CLIP), np.float32(self.prior_logodds)
        tile = self.logodds.tile
        band_rows = max(1, min(tile, BAND_VALUES // max(1, k * w)))
        y = rect.y0
        while y < rect.y1:
            y1 = min(rect.y1, (y // tile + 1) * tile, y + band_rows)
            p = probs[:, y - rect.y0 : y1 - rect.y0]
            clipped = self._buffer(1, p.shape)
            out = self._buffer(2, p.shape)
            # Exactly the operations of logit(np.clip(p)) - l0, without their temporaries.
            np.clip(p, lo, hi, out=clipped)
            np.log(clipped, out=out)
            np.negative(clipped, out=clipped)
            np.log1p(clipped, out=clipped)
            np.subtract(out, clipped, out=out)
            np.subtract(out, prior, out=out)
            self.logodds.add(CellRect(rect.x0, y, rect.x1, y1), out)
            y = y1

    def count_training(self, rect: CellRect) -> None:
        """Count a training image in T without fusing a prediction."""
        self.train_counts = increment_counts(self.train_counts, rect)
        self.updates.append(rect)

    # -------------------------------------------------------------- derived layers
    def probabilities(self) -> np.ndarray:
        """(K, H, W) per-class posterior p(class c present) = sigmoid(l_c) (not normalised over c)."""
        return 1.0 / (1.0 + np.exp(-self.logodds.to_array(np.float32)))

    def semantics(self) -> np.ndarray:
        """(H, W) most probable class per cell (uniform prior: class 0 where never observed)."""
        return self.logodds.argmax().astype(np.uint8)

    def score_layer(self, name: str, unobserved: float) -> np.ndarray:
        """The acquisition layer with ``unobserved`` in cells never observed (what planners maximise)."""
        return np.where(self.hits > 0, self.means[name], np.float32(unobserved)).astype(np.float32)

    def nbytes(self) -> dict[str, int]:
        """Bytes held by each layer (``logodds``: its allocated tiles)."""
        sizes = {"logodds": self.logodds.nbytes, "hits": self.hits.nbytes, "train_counts": self.train_counts.nbytes}
        sizes.update({f"means.{name}": layer.nbytes for name, layer in self.means.items()})
        return sizes

    # -------------------------------------------------------------- persistence
    def save(self, folder: str | os.PathLike[str], store_dtype: str = "float16") -> None:
        with atomic_output_dir(folder) as tmp:
            self.write_into(tmp, store_dtype)

    def write_into(self, folder: Path, store_dtype: str = "float16") -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.logodds.save_npy(folder / "logodds.npy", store_dtype)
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
            stored = np.load(folder / "logodds.npy", mmap_mode="r")
            if stored.shape != tmap.logodds.shape:
                raise ValueError(f"logodds.npy has shape {stored.shape}, meta.json says {tmap.logodds.shape}")
            # Unobserved cells hold the prior as rounded to the stored dtype: that is the tiles' fill.
            fill = np.float32(np.float32(tmap.prior_logodds).astype(stored.dtype))
            tmap.logodds = TiledLayers.from_array(stored, fill, np.float32, tmap.logodds.tile)
            tmap.hits = compact_counts(np.load(folder / "hits.npy"))
            tmap.train_counts = compact_counts(np.load(folder / "train_counts.npy"))
            for name in meta["layers"]:
                tmap.means[name] = np.load(folder / f"{name}.npy").astype(np.float32)
        except (OSError, ValueError) as exc:
            raise DataError(folder, f"incomplete or unreadable map files ({exc})") from None
        return tmap
