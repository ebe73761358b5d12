"""The score planners assume for map cells never observed: fixed, or relative to the observed cells.

A fixed prior must be on the scale of the acquisition function, and the scale of BALD depends on the
network (0.006-0.012 nats mapped for the default network, against the historical 0.1). With a
``quantile`` q the prior is the q-quantile (NumPy's default, linear interpolation) of the acquisition
layer's per-cell means over the observed cells (hit count > 0) of the current map, recomputed at every
decision; the fixed ``fallback`` is used while no cell is observed.

Cost (``ObservedValues``): a sorted array of the observed values plus, per call since its last rebuild,
the sorted values that left it and entered it (read only from the cells under the rectangles fused
since the last call, the map's update log). An order statistic is a bisection over float32 bit patterns
counting with ``np.searchsorted``, and the sorted array is rebuilt (a linear merge) every
``max_chunks`` calls or once the changes reach ``rebuild_fraction`` of it. A decision therefore costs
O(cells of the new images) plus an amortised 1 / max_chunks of a rebuild, not a selection over all
observed cells (figures in docs/benchmarks.md). Only the first call of a mission passes over the grid
(a loaded map has observed cells but no update log).
"""

from __future__ import annotations

import numpy as np

from ippal.mapping.grid import CellRect
from ippal.mapping.terrain import TerrainMap
from ippal.mapping.tiles import TILE_CELLS


class ObservedValues:
    """The multiset of acquisition means over the observed cells of one map layer, kept up to date.

    A snapshot of the layer (float32, NaN where unobserved) is kept per tile of ``tile`` x ``tile``
    cells, allocated where cells are observed; the cells fused since the last call are compared with it.
    The multiset is ``base`` (sorted) minus the ``removed`` chunks plus the ``added`` chunks (one sorted
    pair per call), folded into ``base`` when there are more than ``max_chunks`` pairs or their values
    exceed ``rebuild_fraction * len(base)``. :meth:`kth` bisects over the float32 values' bit patterns
    (32 steps), counting with ``np.searchsorted`` in every array.
    """

    def __init__(
        self,
        tmap: TerrainMap,
        layer: str,
        tile: int = TILE_CELLS,
        rebuild_fraction: float = 1.0,
        max_chunks: int = 16,
    ) -> None:
        if layer not in tmap.means:
            raise KeyError(f"map has no layer '{layer}' (layers: {sorted(tmap.means)})")
        self.tmap, self.layer, self.tile = tmap, layer, int(tile)
        self.rebuild_fraction = float(rebuild_fraction)
        self.max_chunks = int(max_chunks)
        self._snapshot: dict[tuple[int, int], np.ndarray] = {}
        h, w = tmap.grid.shape
        self._seen = len(tmap.updates)
        _, new = self._take([CellRect(0, 0, w, h)])
        self.base = np.sort(new)
        self.removed: list[np.ndarray] = []
        self.added: list[np.ndarray] = []
        self._pending = 0
        self._size = self.base.size

    @property
    def size(self) -> int:
        """How many cells are observed."""
        return self._size

    def _pieces(self, rects: list[CellRect]) -> dict[tuple[int, int], CellRect]:
        """Per tile touched by ``rects``: the bounding box of their cells in it (each tile read once)."""
        t = self.tile
        h, w = self.tmap.grid.shape
        boxes: dict[tuple[int, int], CellRect] = {}
        for rect in rects:
            x0, y0, x1, y1 = max(rect.x0, 0), max(rect.y0, 0), min(rect.x1, w), min(rect.y1, h)
            if x1 <= x0 or y1 <= y0:
                continue
            for ty in range(y0 // t, (y1 - 1) // t + 1):
                for tx in range(x0 // t, (x1 - 1) // t + 1):
                    piece = CellRect(max(x0, tx * t), max(y0, ty * t), min(x1, (tx + 1) * t), min(y1, (ty + 1) * t))
                    box = boxes.get((ty, tx))
                    boxes[(ty, tx)] = (
                        piece
                        if box is None
                        else CellRect(
                            min(box.x0, piece.x0), min(box.y0, piece.y0), max(box.x1, piece.x1), max(box.y1, piece.y1)
                        )
                    )
        return boxes

    def _take(self, rects: list[CellRect]) -> tuple[np.ndarray, np.ndarray]:
        """(old, new) observed values of the cells of ``rects`` (snapshot, map); updates the snapshot."""
        t = self.tile
        h, w = self.tmap.grid.shape
        olds, news = [], []
        for (ty, tx), box in self._pieces(rects).items():
            rows, cols = box.slices
            observed = self.tmap.hits[rows, cols] > 0
            snap = self._snapshot.get((ty, tx))
            if snap is None:
                if not observed.any():
                    continue
                th, tw = min(t, h - ty * t), min(t, w - tx * t)
                snap = self._snapshot[(ty, tx)] = np.full((th, tw), np.nan, np.float32)
            piece = snap[box.y0 - ty * t : box.y1 - ty * t, box.x0 - tx * t : box.x1 - tx * t]
            olds.append(piece[~np.isnan(piece)])
            current = np.where(observed, self.tmap.means[self.layer][rows, cols], np.float32(np.nan))
            piece[...] = current
            news.append(current[observed])
        empty = np.zeros(0, np.float32)
        return (np.concatenate(olds) if olds else empty), (np.concatenate(news) if news else empty)

    def update(self) -> None:
        """Catch up with the rectangles fused since the last call."""
        updates = self.tmap.updates[self._seen :]
        self._seen = len(self.tmap.updates)
        if not updates:
            return
        old, new = self._take(updates)
        self.removed.append(np.sort(old))
        self.added.append(np.sort(new))
        self._pending += old.size + new.size
        self._size += new.size - old.size
        if len(self.added) > self.max_chunks or self._pending > self.rebuild_fraction * max(self.base.size, 1):
            self.sorted_values()

    def sorted_values(self) -> np.ndarray:
        """(N,) float32 ascending means of the N observed cells (folds the pending changes into ``base``)."""
        if not self.added:
            return self.base
        # Stable sort of concatenated sorted runs: NumPy's timsort merges them in linear time.
        values = np.sort(np.concatenate([self.base, *self.added]), kind="stable")
        old = np.sort(np.concatenate(self.removed), kind="stable")
        if old.size:
            # The i-th copy of a value in ``old`` removes the i-th copy of it in ``values``.
            first = np.searchsorted(values, old, "left")
            index = np.arange(old.size)
            starts = np.ones(old.size, bool)
            starts[1:] = old[1:] != old[:-1]
            rank = index - np.maximum.accumulate(np.where(starts, index, 0))  # copies of old[i] before i
            keep = np.ones(values.size, bool)
            keep[first + rank] = False
            values = values[keep]
        self.base, self.removed, self.added, self._pending = values, [], [], 0
        return self.base

    def _count(self, v: np.float32) -> int:
        """How many observed values are <= ``v`` (a float32 key: a float64 one would make NumPy convert
        the whole arrays at every call)."""
        n = int(np.searchsorted(self.base, v, "right"))
        for removed, added in zip(self.removed, self.added, strict=True):
            n += int(np.searchsorted(added, v, "right")) - int(np.searchsorted(removed, v, "right"))
        return n

    def kth(self, k: int) -> float:
        """The k-th smallest observed value (0-based, 0 <= k < :attr:`size`).

        The least float32 v with more than k values <= v is that value; float32 order is the order of
        :func:`_ordered_key` of the bit patterns, so 32 bisection steps over the keys find it.
        """
        lo, hi = _ordered_key(np.float32(-np.inf)), _ordered_key(np.float32(np.inf))
        while lo < hi:
            mid = (lo + hi) // 2
            if self._count(_from_key(mid)) > k:
                hi = mid
            else:
                lo = mid + 1
        return float(_from_key(lo))


def _ordered_key(v: np.float32) -> int:
    """An integer in the order of the float32 ``v`` (not NaN): its bit pattern, negatives mirrored."""
    bits = int(np.array(v, np.float32).view(np.int32))
    return bits if bits >= 0 else -(bits & 0x7FFFFFFF) - 1


def _from_key(key: int) -> np.float32:
    """The float32 of :func:`_ordered_key` ``key``."""
    bits = key if key >= 0 else (-(key + 1)) | -0x80000000
    return np.array(bits, np.int32).view(np.float32)[()]


class UnobservedPrior:
    """The unobserved-cell score at each decision: ``fallback``, or the ``quantile`` of the observed cells.

    Args:
        fallback: the fixed score (the acquisition layer's units), used always when ``quantile`` is None
            and otherwise while no cell is observed.
        quantile: None, or q in (0, 1].
        tile, rebuild_fraction, max_chunks: see :class:`ObservedValues`.
    """

    def __init__(
        self,
        fallback: float,
        quantile: float | None = None,
        tile: int = TILE_CELLS,
        rebuild_fraction: float = 1.0,
        max_chunks: int = 16,
    ) -> None:
        if quantile is not None and not 0.0 < quantile <= 1.0:
            raise ValueError(f"quantile must lie in (0, 1] or be None, got {quantile}")
        self.fallback = float(fallback)
        self.quantile = None if quantile is None else float(quantile)
        self.tile = int(tile)
        self.rebuild_fraction = float(rebuild_fraction)
        self.max_chunks = int(max_chunks)
        self._cache: ObservedValues | None = None

    def value(self, tmap: TerrainMap, layer: str) -> float:
        """The prior for ``tmap``'s layer ``layer`` as it is now (call once per decision)."""
        if self.quantile is None:
            return self.fallback
        cache = self._cache
        if cache is None or cache.tmap is not tmap or cache.layer != layer or cache._seen > len(tmap.updates):
            cache = self._cache = ObservedValues(tmap, layer, self.tile, self.rebuild_fraction, self.max_chunks)
        cache.update()
        n = cache.size
        if n == 0:
            return self.fallback
        # NumPy's default (linear) quantile from the two order statistics around q (n - 1).
        position = self.quantile * (n - 1)
        lo = int(np.floor(position))
        below = cache.kth(lo)
        above = cache.kth(min(lo + 1, n - 1))
        return float(below + (position - lo) * (above - below))
