"""Random-walk exploration baselines: local (image-edge directions) and global (random radius, heading)."""

from __future__ import annotations

import math

import numpy as np

from ippal.planning.base import Planner, PlannerState

DIRECTIONS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


class LocalRandomWalk(Planner):
    """Steps ``step_fp`` footprints toward one of the four image edges, chosen at random.

    A step that would leave the bounds is shortened to the boundary; directions that move less than
    a quarter step that way are dropped and another is drawn. Ends when no direction is affordable.
    Default step: the paper's 50 m on Potsdam (60 m footprint).
    """

    name = "local_random"

    def __init__(self, step_fp: float = 0.83) -> None:
        if step_fp <= 0:
            raise ValueError(f"step_fp must be positive, got {step_fp}")
        self.step_fp = float(step_fp)

    def next_pose(self, state: PlannerState) -> np.ndarray | None:
        step = self.step_fp * self.ctx.footprint_unit
        for k in self.ctx.rng.permutation(4):
            goal = self.clip(state.pose + np.append(DIRECTIONS[k] * step, 0.0))
            moved = float(np.linalg.norm(goal[:2] - state.pose[:2]))
            if moved >= 0.25 * step and self.cost(state.pose, goal) <= state.budget_s:
                return goal
        return None


class GlobalRandomWalk(Planner):
    """Jumps a random distance in [min_radius_fp, max_radius_fp] footprints in a random heading.

    Candidates outside the bounds or the budget are redrawn, up to ``max_tries`` times. Default radii:
    the paper's 30 m and 90 m on Potsdam (60 m footprint).
    """

    name = "global_random"

    def __init__(self, min_radius_fp: float = 0.5, max_radius_fp: float = 1.5, max_tries: int = 1000) -> None:
        if not 0 < min_radius_fp <= max_radius_fp:
            raise ValueError(f"need 0 < min_radius_fp <= max_radius_fp, got {min_radius_fp}, {max_radius_fp}")
        self.min_radius_fp, self.max_radius_fp = float(min_radius_fp), float(max_radius_fp)
        self.max_tries = int(max_tries)

    def next_pose(self, state: PlannerState) -> np.ndarray | None:
        unit = self.ctx.footprint_unit
        rng = self.ctx.rng
        for _ in range(self.max_tries):
            r = rng.uniform(self.min_radius_fp, self.max_radius_fp) * unit
            theta = rng.uniform(0.0, 2.0 * math.pi)
            goal = state.pose + np.array([r * math.cos(theta), r * math.sin(theta), 0.0])
            goal[2] = self.ctx.altitude_m
            if self.in_bounds(goal) and self.cost(state.pose, goal) <= state.budget_s:
                return goal
        return None
