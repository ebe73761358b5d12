"""Flight time between poses: straight legs, trapezoidal velocity profile, starting and ending at rest."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ippal.config.schema import check


@dataclass(frozen=True)
class DynamicsConfig:
    """Maximum speed and acceleration (config section ``uav.dynamics``)."""

    max_velocity_mps: float = 2.0
    max_acceleration_mps2: float = 2.0

    def __post_init__(self) -> None:
        check(self.max_velocity_mps > 0, self, "max_velocity_mps", "a positive speed in m/s")
        check(self.max_acceleration_mps2 > 0, self, "max_acceleration_mps2", "a positive acceleration in m/s^2")


def flight_time(start: np.ndarray, goal: np.ndarray, dynamics: DynamicsConfig) -> np.ndarray | float:
    """Seconds to fly from ``start`` to ``goal`` (each ``(..., 3)`` metres; broadcasts).

    Accelerate at ``a`` to ``v``, cruise, decelerate to rest. If the leg is shorter than ``v^2 / a`` the
    UAV never reaches ``v`` and the profile is triangular: ``t = 2 sqrt(d / a)``. Otherwise
    ``t = d / v + v / a``.
    """
    v, a = dynamics.max_velocity_mps, dynamics.max_acceleration_mps2
    d = np.linalg.norm(np.asarray(goal, float) - np.asarray(start, float), axis=-1)
    switch = v * v / a
    t = np.where(d < switch, 2.0 * np.sqrt(d / a), d / v + v / a)
    return float(t) if np.ndim(t) == 0 else t
