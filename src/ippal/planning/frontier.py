"""Frontier-based planner: greedy choice among candidates spaced along the frontier of explored space."""

from __future__ import annotations

import cv2
import numpy as np

from ippal.planning.base import PlannerState
from ippal.planning.objective import MapPlanner


class FrontierPlanner(MapPlanner):
    """The next pose maximises gain = S / (T + 1) over frontier candidates (the paper's eq. 8).

    Explored space is where the hit map is non-zero (tracked at block resolution); the frontier is the
    unexplored space bordering it, every piece of it (all blobs and holes, not one arbitrary contour),
    sampled every ``spacing_fp`` footprints along its contours. Candidates are clipped into the
    bounds; the current pose and unaffordable candidates are skipped. With no frontier left (the
    whole world explored) a lattice of ``spacing_fp`` candidates is used instead.
    ``blocks_per_footprint`` sets the resolution of the footprint sums (blocks per footprint side).

    Default spacing: the paper's 100 cells of 0.15 m with its 60 m footprint.
    """

    name = "frontier"

    def __init__(self, spacing_fp: float = 0.25, blocks_per_footprint: int = 16) -> None:
        if spacing_fp <= 0:
            raise ValueError(f"spacing_fp must be positive, got {spacing_fp}")
        super().__init__(blocks_per_footprint)
        self.spacing_fp = float(spacing_fp)

    def candidates(self) -> np.ndarray:
        """Frontier candidates (N, 2) in metres, inside the bounds."""
        assert self.objective is not None
        maps = self.objective.maps
        explored = maps.explored().astype(np.uint8)
        # Frontier: unexplored blocks next to explored ones (the world's edge is not a frontier).
        frontier = (cv2.dilate(explored, np.ones((3, 3), np.uint8)) > 0) & (explored == 0)
        block_m = self.objective.block_m
        step = max(1, round(self.spacing_fp * self.ctx.footprint_unit / block_m))
        contours, _ = cv2.findContours(frontier.astype(np.uint8), cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
        points = [c.reshape(-1, 2)[::step] for c in contours if len(c)]
        if points:
            xy = (np.concatenate(points).astype(np.float64) + 0.5) * block_m
        else:
            x0, y0, x1, y1 = self.ctx.bounds
            spacing = self.spacing_fp * self.ctx.footprint_unit
            gx, gy = np.meshgrid(np.arange(x0, x1 + 1e-9, spacing), np.arange(y0, y1 + 1e-9, spacing))
            xy = np.stack([gx.ravel(), gy.ravel()], axis=1)
        xy = self.clip(np.concatenate([xy, np.full((len(xy), 1), self.ctx.altitude_m)], axis=1))[:, :2]
        return np.unique(np.round(xy, 3), axis=0)

    def next_pose(self, state: PlannerState) -> np.ndarray | None:
        objective = self.objective_for(state)
        xy = self.candidates()
        goals = np.concatenate([xy, np.full((len(xy), 1), self.ctx.altitude_m)], axis=1)
        far = np.linalg.norm(xy - state.pose[:2], axis=1) >= 0.25 * self.ctx.footprint_unit
        affordable = self.cost(state.pose, goals) <= state.budget_s
        ok = far & affordable
        if not ok.any():
            return None
        gains = np.where(ok, objective.gains(xy), -np.inf)
        return goals[int(np.argmax(gains))]
