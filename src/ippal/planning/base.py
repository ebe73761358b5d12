"""The planner interface: ``next_pose(state) -> pose | None``.

A planner is constructed from its YAML hyper-parameters (lengths in *footprints*: multiples of the
camera footprint side at the flight altitude, so that defaults scale with the world and the camera),
``reset`` once per mission with a :class:`MissionContext`, then asked for one pose per decision. It
must return a pose inside the bounds whose flight time from the current pose fits the remaining
budget, or None to end the mission. Randomness comes only from ``context.rng``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ippal.mapping.grid import Grid
from ippal.mapping.terrain import TerrainMap
from ippal.uav.flight import DynamicsConfig, flight_time


@dataclass
class MissionContext:
    """What a planner knows about a mission before it starts."""

    bounds: tuple[float, float, float, float]
    """(x_min, y_min, x_max, y_max) of poses whose footprint lies inside the world (metres)."""
    altitude_m: float
    footprint_m: tuple[float, float]
    dynamics: DynamicsConfig
    grid: Grid
    budget_s: float
    mission_index: int
    rng: np.random.Generator

    @property
    def footprint_unit(self) -> float:
        """One footprint: the shorter side of the camera footprint, in metres."""
        return float(min(self.footprint_m))


@dataclass
class PlannerState:
    """The situation at a decision: where the UAV is, what is left, what the maps say."""

    pose: np.ndarray
    budget_s: float
    maps: TerrainMap
    score_name: str
    """Acquisition layer of ``maps`` the objective uses (e.g. 'uncertainty' or 'novelty')."""
    unobserved_prior: float
    """Score assumed for cells never observed."""
    image_scores: np.ndarray | None = None
    """(h, w) acquisition scores of the image just taken at ``pose`` (for the local planner)."""
    step: int = 0


class Planner(ABC):
    """Base class; subclasses implement :meth:`next_pose` (and may extend :meth:`reset`)."""

    name = "planner"

    def reset(self, context: MissionContext) -> None:
        self.ctx = context

    @abstractmethod
    def next_pose(self, state: PlannerState) -> np.ndarray | None:
        """The next measurement pose (3,) in metres, or None to end the mission."""

    # ----------------------------------------------------------------- helpers
    def cost(self, start: np.ndarray, goals: np.ndarray) -> np.ndarray | float:
        """Flight time(s) in seconds from ``start`` to ``goals`` (3,) or (N, 3)."""
        return flight_time(start, goals, self.ctx.dynamics)

    def in_bounds(self, poses: np.ndarray) -> np.ndarray | bool:
        x0, y0, x1, y1 = self.ctx.bounds
        p = np.asarray(poses)
        eps = 1e-6
        return (p[..., 0] >= x0 - eps) & (p[..., 0] <= x1 + eps) & (p[..., 1] >= y0 - eps) & (p[..., 1] <= y1 + eps)

    def clip(self, poses: np.ndarray) -> np.ndarray:
        x0, y0, x1, y1 = self.ctx.bounds
        p = np.array(poses, dtype=float, copy=True)
        p[..., 0] = np.clip(p[..., 0], x0, x1)
        p[..., 1] = np.clip(p[..., 1], y0, y1)
        p[..., 2] = self.ctx.altitude_m
        return p

    def at_altitude(self, x: float, y: float) -> np.ndarray:
        return np.array([x, y, self.ctx.altitude_m], dtype=float)
