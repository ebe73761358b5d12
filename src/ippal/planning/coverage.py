"""Coverage: a precomputed lawnmower pattern (the classical baseline)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ippal.planning.base import MissionContext, Planner, PlannerState


class CoveragePlanner(Planner):
    """Boustrophedon lanes over the whole world.

    Mission ``m`` uses step ``step_fp[m % len(step_fp)]`` (in footprints) and alternates the lane
    direction: even missions sweep rows along x, odd missions columns along y. Lanes and waypoints
    are spaced *at most* one step apart, evenly between the bounds (so a step of one footprint leaves
    no gaps). The pattern starts at the corner nearest to the UAV. When the next waypoint is out of
    budget the mission ends. ``alternate: false`` sweeps rows in every mission.

    Defaults: the paper's Potsdam steps 30/50/70 m with its 60 m footprint.
    """

    name = "coverage"

    def __init__(self, step_fp: Sequence[float] = (0.5, 0.83, 1.17), alternate: bool = True) -> None:
        if not step_fp or min(step_fp) <= 0:
            raise ValueError(f"step_fp must be positive footprint multiples, got {list(step_fp)}")
        self.step_fp = [float(s) for s in step_fp]
        self.alternate = bool(alternate)
        self.waypoints: list[np.ndarray] = []

    def reset(self, context: MissionContext) -> None:
        super().reset(context)
        self.waypoints = []
        self._planned = False

    def pattern(self, start: np.ndarray) -> list[np.ndarray]:
        """All waypoints of this mission's lawnmower, beginning at the corner nearest ``start``."""
        ctx = self.ctx
        step = self.step_fp[ctx.mission_index % len(self.step_fp)] * ctx.footprint_unit
        x0, y0, x1, y1 = ctx.bounds
        xs = _even(x0, x1, step)
        ys = _even(y0, y1, step)
        along_x = not (self.alternate and ctx.mission_index % 2 == 1)
        best: list[np.ndarray] | None = None
        for flip_x in (False, True):
            for flip_y in (False, True):
                ax = xs[::-1] if flip_x else xs
                ay = ys[::-1] if flip_y else ys
                points = []
                if along_x:
                    for k, y in enumerate(ay):
                        row = ax if k % 2 == 0 else ax[::-1]
                        points.extend(self.at_altitude(x, y) for x in row)
                else:
                    for k, x in enumerate(ax):
                        col = ay if k % 2 == 0 else ay[::-1]
                        points.extend(self.at_altitude(x, y) for y in col)
                if best is None or np.linalg.norm(points[0][:2] - start[:2]) < np.linalg.norm(best[0][:2] - start[:2]):
                    best = points
        assert best is not None
        return best

    def next_pose(self, state: PlannerState) -> np.ndarray | None:
        if not self._planned:
            self.waypoints = self.pattern(state.pose)
            self._planned = True
        while self.waypoints and np.linalg.norm(self.waypoints[0][:2] - state.pose[:2]) < 1e-6:
            self.waypoints.pop(0)
        if not self.waypoints:
            return None
        goal = self.waypoints[0]
        if self.cost(state.pose, goal) > state.budget_s:
            return None
        return self.waypoints.pop(0)


def _even(lo: float, hi: float, step: float) -> np.ndarray:
    """Evenly spaced positions from lo to hi, at most ``step`` apart (one position if hi <= lo)."""
    if hi - lo <= 1e-9:
        return np.array([0.5 * (lo + hi)])
    n = math.ceil((hi - lo) / step - 1e-9) + 1
    return np.linspace(lo, hi, n)
