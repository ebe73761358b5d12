"""Optimisation-based planner: greedy path over a lattice, refined by CMA-ES (the paper's "Optimisation")."""

from __future__ import annotations

import math

import numpy as np

from ippal.planning.base import MissionContext, PlannerState
from ippal.planning.objective import MapPlanner


class CMAESPlanner(MapPlanner):
    """Receding-horizon path of ``horizon`` poses; the first pose is flown.

    1. Greedy: each next pose is the lattice point (spacing ``lattice_fp`` footprints) with the best
       value gain / (cost + 1 s) given the poses chosen before it (forward-simulated training counts);
       points closer than one lattice step to the previous pose are skipped, the path respects the
       budget.
    2. CMA-ES (the ``cma`` package) refines all poses jointly in continuous space within the bounds,
       maximising the sum of step values, legs from the current pose on (the upstream code ignored
       the first leg). Initial step sizes ``sigma_fp`` footprints, ``popsize`` x ``maxiter``.
    3. The better of the greedy and the CMA-ES path is kept, so the result never scores below its
       greedy initialisation.

    Defaults: the paper's Potsdam lattice 40 m and sigma 30 m with its 60 m footprint.
    """

    name = "cmaes"

    def __init__(
        self,
        horizon: int = 5,
        lattice_fp: float = 0.67,
        sigma_fp: float = 0.5,
        popsize: int = 12,
        maxiter: int = 45,
        blocks_per_footprint: int = 16,
    ) -> None:
        if horizon < 1 or lattice_fp <= 0 or sigma_fp <= 0 or popsize < 2 or maxiter < 0:
            raise ValueError("need horizon >= 1, lattice_fp > 0, sigma_fp > 0, popsize >= 2, maxiter >= 0")
        self.horizon, self.lattice_fp, self.sigma_fp = int(horizon), float(lattice_fp), float(sigma_fp)
        super().__init__(blocks_per_footprint)
        self.popsize, self.maxiter = int(popsize), int(maxiter)
        self.last: dict[str, float] = {}

    def reset(self, context: MissionContext) -> None:
        super().reset(context)
        x0, y0, x1, y1 = context.bounds
        spacing = self.lattice_fp * context.footprint_unit
        nx = max(1, math.ceil((x1 - x0) / spacing - 1e-9) + 1)
        ny = max(1, math.ceil((y1 - y0) / spacing - 1e-9) + 1)
        gx, gy = np.meshgrid(np.linspace(x0, x1, nx), np.linspace(y0, y1, ny))
        self.lattice = np.stack([gx.ravel(), gy.ravel()], axis=1)
        self.lattice_step = min((x1 - x0) / max(nx - 1, 1), (y1 - y0) / max(ny - 1, 1)) if nx * ny > 1 else 0.0

    # ----------------------------------------------------------------- path value
    def path_values(self, start: np.ndarray, paths: np.ndarray, budget: float) -> np.ndarray:
        """Total value of each path (P, K, 2); steps beyond the budget or of zero length count 0."""
        assert self.objective is not None
        z = self.ctx.altitude_m
        p, k = paths.shape[:2]
        full = np.concatenate([paths, np.full((p, k, 1), z)], axis=2)
        prev = np.concatenate([np.broadcast_to(start, (p, 1, 3)), full[:, :-1]], axis=1)
        legs = self.cost(prev, full)
        steps = self.objective.path_values(start[:2], paths, legs)
        within = np.cumsum(legs, axis=1) <= budget + 1e-9
        moved = np.linalg.norm(full - prev, axis=2) > 1e-6
        return np.where(within & moved, steps, 0.0).sum(axis=1)

    def greedy(self, start: np.ndarray, budget: float) -> np.ndarray:
        assert self.objective is not None
        z = self.ctx.altitude_m
        lattice3 = np.concatenate([self.lattice, np.full((len(self.lattice), 1), z)], axis=1)
        gains_base = None
        path: list[np.ndarray] = []
        prev, left = start, budget
        for _ in range(self.horizon):
            costs = self.cost(prev, lattice3)
            extra = sum(self.objective.overlap_cells(self.lattice, p[None, :]) for p in path) if path else 0.0
            if gains_base is None:
                gains_base = self.objective.score_sums(self.lattice), self.objective.train_sums(self.lattice)
            gains = gains_base[0] / (gains_base[1] + extra + 1.0)
            far = np.linalg.norm(self.lattice - prev[:2], axis=1) >= self.lattice_step - 1e-6
            ok = far & (costs <= left)
            if not ok.any():
                break
            values = np.where(ok, gains / (costs + 1.0), -np.inf)
            best = int(np.argmax(values))
            path.append(self.lattice[best].copy())
            left -= float(costs[best])
            prev = lattice3[best]
        while len(path) < self.horizon:  # pad with the last pose: zero-length legs are worth nothing
            path.append(path[-1].copy() if path else start[:2].copy())
        return np.array(path)

    def optimise(self, start: np.ndarray, greedy: np.ndarray, budget: float) -> tuple[np.ndarray, float, float]:
        """(best path, its value, the greedy value)."""
        import cma

        greedy_value = float(self.path_values(start, greedy[None], budget)[0])
        if self.maxiter == 0:
            return greedy, greedy_value, greedy_value
        x0, y0, x1, y1 = self.ctx.bounds
        lower = np.tile([x0, y0], self.horizon)
        upper = np.tile([x1, y1], self.horizon)
        if np.any(upper - lower <= 1e-9):
            return greedy, greedy_value, greedy_value
        sigma = self.sigma_fp * self.ctx.footprint_unit
        es = cma.CMAEvolutionStrategy(
            np.clip(greedy.ravel(), lower, upper),
            sigma,
            {
                "bounds": [lower.tolist(), upper.tolist()],
                "popsize": self.popsize,
                "maxiter": self.maxiter,
                "seed": int(self.ctx.rng.integers(1, 2**31 - 1)),
                "verbose": -9,
                "tolfun": 0,
                "tolx": 0,
                "tolfunhist": 0,
                "tolstagnation": 10**9,
            },
        )
        best_path, best_value = greedy, greedy_value
        while not es.stop():
            candidates = np.asarray(es.ask())
            values = self.path_values(start, candidates.reshape(len(candidates), self.horizon, 2), budget)
            es.tell(list(candidates), (-values).tolist())
            k = int(np.argmax(values))
            if values[k] > best_value:
                best_value, best_path = float(values[k]), candidates[k].reshape(self.horizon, 2)
        return best_path, best_value, greedy_value

    def next_pose(self, state: PlannerState) -> np.ndarray | None:
        self.objective_for(state)
        start = np.asarray(state.pose, float)
        greedy = self.greedy(start, state.budget_s)
        path, value, greedy_value = self.optimise(start, greedy, state.budget_s)
        self.last = {"value": value, "greedy_value": greedy_value}
        goal = self.clip(np.array([*path[0], self.ctx.altitude_m]))
        if np.linalg.norm(goal[:2] - start[:2]) < 1e-6 or self.cost(start, goal) > state.budget_s:
            return None
        return goal
