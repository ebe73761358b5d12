"""The one objective of all map-based planners (the paper's eqs. 8-10), fast at paper scale.

The information of a measurement at pose p is

    gain(p) = S(p) / (T(p) + 1)

with S(p) the sum of the acquisition layer under p's footprint (unobserved cells count with the
acquisition function's prior) and T(p) the sum of the training counts under it. Multi-step planners
divide each step's gain by its flight cost, value = gain / (cost + 1 s), and forward-simulate T along
a candidate path: every earlier pose of the path adds one training image, so T(p_j) grows by the
overlap area of the footprints of p_1 .. p_{j-1} with p_j's. No map is copied.

Footprint sums come from summed-area tables (:class:`ippal.mapping.sums.SummedArea`) of *block sums*
(blocks of ``block`` x ``block`` cells, about 1/16 of a footprint side), kept up to date incrementally
from the map's update log: only the blocks under the last fused image are recomputed, so a decision
costs O(blocks), not O(cells), even on a 6000 x 6000 map. Footprint edges that fall inside a block are
handled by interpolating the table bilinearly, exact for layers that are constant within blocks.

The unobserved prior may change between decisions (``acquisition.prior_quantile``): the block sums
keep the observed cells' scores and the unobserved cell counts apart, score = observed sum + prior x
unobserved cells, so a new prior costs one O(blocks) table rebuild, no pass over the cells.
"""

from __future__ import annotations

import math

import numpy as np

from ippal.mapping.sums import SummedArea
from ippal.mapping.terrain import TerrainMap
from ippal.planning.base import MissionContext, Planner, PlannerState

STEP_COST_OFFSET_S = 1.0
STRIP_CELLS = 2**21  # map cells summed at a time when the block sums are built


class BlockMaps:
    """Block sums of the score layer (with the unobserved prior), of T, and of observed cells.

    ``score`` sums the layer with unobserved cells at :attr:`prior` directly (with a fixed prior the
    sums are those of the map, to the last bit); ``observed_score`` sums the observed cells only,
    ``observed`` counts them and ``area`` counts all cells, so that a new prior gives
    ``score = observed_score + prior * (area - observed)`` without reading the cells.
    """

    def __init__(self, tmap: TerrainMap, layer: str, prior: float, block: int) -> None:
        self.tmap = tmap
        self.layer = layer
        self.prior = float(prior)
        self.block = max(1, int(block))
        h, w = tmap.grid.shape
        self.bh, self.bw = math.ceil(h / self.block), math.ceil(w / self.block)
        self.score = np.zeros((self.bh, self.bw), np.float64)
        self.observed_score = np.zeros((self.bh, self.bw), np.float64)
        self.train = np.zeros((self.bh, self.bw), np.float64)
        self.observed = np.zeros((self.bh, self.bw), np.float64)
        self.area = np.zeros((self.bh, self.bw), np.float64)
        self._seen = 0
        rows = max(1, STRIP_CELLS // max(1, w * self.block))  # block rows per strip: bounded temporaries
        for by in range(0, self.bh, rows):
            self._refresh(by, min(self.bh, by + rows), 0, self.bw)
        self._seen = len(tmap.updates)
        self._tables()

    def _refresh(self, by0: int, by1: int, bx0: int, bx1: int) -> None:
        b = self.block
        h, w = self.tmap.grid.shape
        y0, y1, x0, x1 = by0 * b, min(by1 * b, h), bx0 * b, min(bx1 * b, w)
        hits = self.tmap.hits[y0:y1, x0:x1]
        observed = hits > 0
        means = self.tmap.means[self.layer][y0:y1, x0:x1]
        score = np.where(observed, means, np.float32(self.prior))
        observed_score = np.where(observed, means, np.float32(0.0))
        train = self.tmap.train_counts[y0:y1, x0:x1]
        ph, pw = (by1 - by0) * b - (y1 - y0), (bx1 - bx0) * b - (x1 - x0)
        ones = np.ones_like(score, dtype=np.float64)
        targets = (
            (self.score, score),
            (self.observed_score, observed_score),
            (self.train, train),
            (self.observed, observed),
            (self.area, ones),
        )
        for target, values in targets:
            padded = np.pad(values.astype(np.float64), ((0, ph), (0, pw)))
            target[by0:by1, bx0:bx1] = padded.reshape(by1 - by0, b, bx1 - bx0, b).sum(axis=(1, 3))

    def _tables(self) -> None:
        self.score_sat = SummedArea(self.score)
        self.train_sat = SummedArea(self.train)

    def sync(self, prior: float | None = None) -> None:
        """Bring the block sums up to date with the rectangles fused since the last call and, if given,
        with a new unobserved ``prior``."""
        updates = self.tmap.updates[self._seen :]
        if prior is not None and float(prior) != self.prior:
            self.prior = float(prior)
            self.score = self.observed_score + self.prior * (self.area - self.observed)
            if not updates:
                self._tables()
                return
        if not updates:
            return
        b = self.block
        for rect in updates:
            self._refresh(rect.y0 // b, min(self.bh, -(-rect.y1 // b)), rect.x0 // b, min(self.bw, -(-rect.x1 // b)))
        self._seen = len(self.tmap.updates)
        self._tables()

    def explored(self, threshold: float = 0.5) -> np.ndarray:
        """(bh, bw) bool: blocks whose observed share reaches ``threshold``."""
        return self.observed >= threshold * np.maximum(self.area, 1.0)


class Objective:
    """Footprint sums and gains for the current map state (call :meth:`sync` once per decision)."""

    def __init__(
        self,
        tmap: TerrainMap,
        layer: str,
        prior: float,
        footprint_m: tuple[float, float],
        blocks_per_footprint: int = 16,
    ) -> None:
        self.tmap = tmap
        self.cell = tmap.grid.cell_m
        self.footprint_m = footprint_m
        fp_cells = min(footprint_m) / self.cell
        block = max(1, int(fp_cells // blocks_per_footprint))
        self.maps = BlockMaps(tmap, layer, prior, block)
        self.block_m = block * self.cell
        self.footprint_area_cells = (footprint_m[0] / self.cell) * (footprint_m[1] / self.cell)

    def sync(self, prior: float | None = None) -> None:
        """Catch up with the map (and with a new unobserved ``prior``, if given); once per decision."""
        self.maps.sync(prior)

    def _corners(self, xy: np.ndarray) -> tuple[np.ndarray, ...]:
        hw, hh = self.footprint_m[0] / 2, self.footprint_m[1] / 2
        b = self.block_m
        return (xy[..., 0] - hw) / b, (xy[..., 1] - hh) / b, (xy[..., 0] + hw) / b, (xy[..., 1] + hh) / b

    def _sums(self, sat: SummedArea, xy: np.ndarray) -> np.ndarray:
        return sat.area_sums(*self._corners(xy))

    def score_sums(self, xy: np.ndarray) -> np.ndarray:
        """Sum of the acquisition layer under footprints centred at ``xy`` (..., 2) metres."""
        return self._sums(self.maps.score_sat, np.asarray(xy, float))

    def train_sums(self, xy: np.ndarray) -> np.ndarray:
        """Sum of the training counts under footprints centred at ``xy`` (..., 2) metres."""
        return self._sums(self.maps.train_sat, np.asarray(xy, float))

    def gains(self, xy: np.ndarray, extra_train: np.ndarray | float = 0.0) -> np.ndarray:
        """S / (T + extra + 1) for footprints at ``xy``; ``extra_train`` adds simulated training counts."""
        xy = np.asarray(xy, float)
        return self.score_sums(xy) / (self.train_sums(xy) + extra_train + 1.0)

    def gain_at(self, x: float, y: float, extra_train: float = 0.0) -> float:
        """Scalar :meth:`gains` without NumPy dispatch overhead (for tree search)."""
        hw, hh = self.footprint_m[0] / 2, self.footprint_m[1] / 2
        b = self.block_m
        x0, y0, x1, y1 = (x - hw) / b, (y - hh) / b, (x + hw) / b, (y + hh) / b
        s = self.maps.score_sat.area_sum(x0, y0, x1, y1)
        t = self.maps.train_sat.area_sum(x0, y0, x1, y1)
        return s / (t + extra_train + 1.0)

    def overlap_cells(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Intersection areas (in cells) of footprints centred at ``a`` (..., 2) and ``b`` (..., 2)."""
        dx = np.maximum(0.0, self.footprint_m[0] - np.abs(a[..., 0] - b[..., 0]))
        dy = np.maximum(0.0, self.footprint_m[1] - np.abs(a[..., 1] - b[..., 1]))
        return dx * dy / (self.cell * self.cell)

    def path_values(self, start: np.ndarray, paths: np.ndarray, costs: np.ndarray) -> np.ndarray:
        """Per-step values (P, K) of paths (P, K, 2) from ``start``: gain_j / (cost_j + 1 s).

        ``costs`` (P, K) are the leg flight times (start -> p_1 included). The training counts under
        p_j include one image at each of p_1 .. p_{j-1} (forward simulation by footprint overlaps).
        """
        paths = np.asarray(paths, float)
        p, k = paths.shape[:2]
        extra = np.zeros((p, k))
        for j in range(1, k):
            extra[:, j] = self.overlap_cells(paths[:, :j], paths[:, j : j + 1]).sum(axis=1)
        return self.gains(paths, extra) / (costs + STEP_COST_OFFSET_S)


class MapPlanner(Planner):
    """Base of the map-based planners: one :class:`Objective` per mission, synced at every decision."""

    def __init__(self, blocks_per_footprint: int = 16) -> None:
        if blocks_per_footprint < 1:
            raise ValueError(f"blocks_per_footprint must be >= 1, got {blocks_per_footprint}")
        self.blocks_per_footprint = int(blocks_per_footprint)
        self.objective: Objective | None = None

    def reset(self, context: MissionContext) -> None:
        super().reset(context)
        self.objective = None

    def objective_for(self, state: PlannerState) -> Objective:
        """The mission's objective over ``state.maps``, up to date with every image fused so far and
        with the decision's unobserved prior."""
        if self.objective is None or self.objective.tmap is not state.maps:
            self.objective = Objective(
                state.maps, state.score_name, state.unobserved_prior, self.ctx.footprint_m, self.blocks_per_footprint
            )
        self.objective.sync(state.unobserved_prior)
        return self.objective
