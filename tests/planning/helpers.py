"""A planner-only mission simulator for tests: no perception, maps updated with a given score layer."""

from __future__ import annotations

import numpy as np

from ippal.mapping.grid import Grid
from ippal.mapping.terrain import Observation, TerrainMap
from ippal.planning.base import MissionContext, Planner, PlannerState
from ippal.uav.flight import DynamicsConfig, flight_time

FOOTPRINT = (32.0, 32.0)


def context(size_m=(320.0, 320.0), budget=300.0, mission=0, seed=0, cell=2.0) -> MissionContext:
    half = FOOTPRINT[0] / 2
    return MissionContext(
        (half, half, size_m[0] - half, size_m[1] - half),
        16.0,
        FOOTPRINT,
        DynamicsConfig(),
        Grid.for_world(size_m, cell),
        budget,
        mission,
        np.random.default_rng(seed),
    )


def simulate(
    planner: Planner,
    ctx: MissionContext,
    truth: np.ndarray | None = None,
    start: tuple[float, float] | None = None,
    tmap: TerrainMap | None = None,
    prior: float = 0.0,
    max_steps: int = 500,
) -> tuple[np.ndarray, TerrainMap]:
    """Fly ``planner`` like the mission runner does; ``truth`` (H, W) is the uncertainty it observes.

    Asserts at every decision that the pose is inside the bounds and the leg fits the budget.
    """
    grid = ctx.grid
    truth = np.zeros(grid.shape, np.float32) if truth is None else truth
    tmap = tmap or TerrainMap(grid, 2)
    pose = np.array([*(start or ctx.bounds[:2]), ctx.altitude_m])
    budget = ctx.budget_s
    planner.reset(ctx)
    poses = []
    for step in range(max_steps):
        rect = grid.footprint(pose[0], pose[1], FOOTPRINT)
        rows, cols = rect.slices
        scores = truth[rows, cols]
        tmap.fuse(Observation(rect, np.full((2, *scores.shape), 0.5, np.float32), {"uncertainty": scores}, True))
        poses.append(pose.copy())
        goal = planner.next_pose(PlannerState(pose, budget, tmap, "uncertainty", prior, scores, step))
        if goal is None:
            break
        x0, y0, x1, y1 = ctx.bounds
        assert x0 - 1e-6 <= goal[0] <= x1 + 1e-6 and y0 - 1e-6 <= goal[1] <= y1 + 1e-6, goal
        cost = flight_time(pose, goal, ctx.dynamics)
        assert cost <= budget + 1e-9, (cost, budget)
        budget -= cost
        pose = np.asarray(goal, float)
    return np.array(poses), tmap
