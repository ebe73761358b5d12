"""The score planners assume for map cells never observed: fixed, or relative to the observed cells.

A fixed prior must be on the scale of the acquisition function, and the scale of BALD depends on the
network (0.006-0.012 nats mapped for the default network, against the historical 0.1). With a
``quantile`` q the prior is the q-quantile (NumPy's default, linear interpolation) of the acquisition
layer's per-cell means over the observed cells (hit count > 0) of the current map, recomputed at every
decision; the fixed ``fallback`` is used while no cell is observed.

Cost: the observed values are cached per tile of ``tile`` x ``tile`` cells and refreshed only for the
tiles under rectangles fused since the last call (the map's update log), so a decision reads the
observed cells once (a concatenation and an O(n) selection, ``np.quantile``) and never scans the whole
grid after the first call of a mission.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ippal.mapping.grid import CellRect
from ippal.mapping.terrain import TerrainMap
from ippal.mapping.tiles import TILE_CELLS


@dataclass
class ObservedValues:
    """The acquisition means of the observed cells of one map layer, cached per tile (1-D float32 each)."""

    tmap: TerrainMap
    layer: str
    tile: int = TILE_CELLS
    _values: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)
    _seen: int = 0

    def __post_init__(self) -> None:
        if self.layer not in self.tmap.means:
            raise KeyError(f"map has no layer '{self.layer}' (layers: {sorted(self.tmap.means)})")
        h, w = self.tmap.grid.shape
        self._tiles_y, self._tiles_x = -(-h // self.tile), -(-w // self.tile)
        # The first call scans every tile once: a loaded map has observed cells without an update log.
        for ty in range(self._tiles_y):
            for tx in range(self._tiles_x):
                self._refresh((ty, tx))
        self._seen = len(self.tmap.updates)

    def _refresh(self, key: tuple[int, int]) -> None:
        t = self.tile
        rows = slice(key[0] * t, (key[0] + 1) * t)
        cols = slice(key[1] * t, (key[1] + 1) * t)
        observed = self.tmap.hits[rows, cols] > 0
        if observed.any():
            self._values[key] = self.tmap.means[self.layer][rows, cols][observed]
        else:
            self._values.pop(key, None)

    def _keys(self, rect: CellRect) -> set[tuple[int, int]]:
        t = self.tile
        y1, x1 = min(rect.y1, self._tiles_y * t), min(rect.x1, self._tiles_x * t)
        if rect.y0 >= y1 or rect.x0 >= x1:
            return set()
        return {
            (ty, tx) for ty in range(rect.y0 // t, (y1 - 1) // t + 1) for tx in range(rect.x0 // t, (x1 - 1) // t + 1)
        }

    def values(self) -> np.ndarray:
        """(N,) float32 means of the N observed cells (tile order), up to date with every fused image."""
        updates = self.tmap.updates[self._seen :]
        keys: set[tuple[int, int]] = set()
        for rect in updates:
            keys |= self._keys(rect)
        for key in keys:
            self._refresh(key)
        self._seen = len(self.tmap.updates)
        if not self._values:
            return np.zeros(0, np.float32)
        return np.concatenate(list(self._values.values()))


class UnobservedPrior:
    """The unobserved-cell score at each decision: ``fallback``, or the ``quantile`` of the observed cells.

    Args:
        fallback: the fixed score (the acquisition layer's units), used always when ``quantile`` is None
            and otherwise while no cell is observed.
        quantile: None, or q in (0, 1].
    """

    def __init__(self, fallback: float, quantile: float | None = None, tile: int = TILE_CELLS) -> None:
        if quantile is not None and not 0.0 < quantile <= 1.0:
            raise ValueError(f"quantile must lie in (0, 1] or be None, got {quantile}")
        self.fallback = float(fallback)
        self.quantile = None if quantile is None else float(quantile)
        self.tile = int(tile)
        self._cache: ObservedValues | None = None

    def value(self, tmap: TerrainMap, layer: str) -> float:
        """The prior for ``tmap``'s layer ``layer`` as it is now (call once per decision)."""
        if self.quantile is None:
            return self.fallback
        cache = self._cache
        if cache is None or cache.tmap is not tmap or cache.layer != layer or cache._seen > len(tmap.updates):
            cache = self._cache = ObservedValues(tmap, layer, self.tile)
        values = cache.values()
        if values.size == 0:
            return self.fallback
        return float(np.quantile(values, self.quantile))
