"""Sampling-based planner: Monte Carlo tree search over step-size x heading actions (the paper's "Sampling").

Written from the paper's description; the authors' released planner crashes on its first reward.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ippal.planning.base import MissionContext, PlannerState
from ippal.planning.objective import STEP_COST_OFFSET_S, MapPlanner
from ippal.uav.flight import flight_time

HEADINGS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


class _Node:
    __slots__ = ("budget", "children", "depth", "parent_reward", "path", "untried", "value", "visits", "xy")

    def __init__(self, xy: tuple[float, float], budget: float, depth: int, path: tuple, reward: float) -> None:
        self.xy = xy
        self.budget = budget
        self.depth = depth
        self.path = path  # poses from the root's first child down to this node
        self.parent_reward = reward
        self.children: dict[int, _Node] = {}
        self.untried: list[int] | None = None
        self.visits = 0
        self.value = 0.0


class MCTSPlanner(MapPlanner):
    """UCT over actions = 4 headings (image edges) x ``step_fp`` step sizes, depth ``horizon``.

    A simulation selects children by UCT (values normalised to [0, 1] by the range seen so far, plus
    ``exploration`` x sqrt(ln N / n)), expands one untried action, rolls out uniformly random valid
    actions to the horizon or the budget, and backs up the discounted return. The reward of a step
    p -> p' is gain(p') / (cost(p, p') + 1 s) with the training counts forward-simulated along the
    tree path (the paper's eq. 10). After ``simulations`` simulations the root child with the best mean
    value is flown. Actions leaving the bounds or the budget are invalid; no maps are copied.

    Default steps: the paper's Potsdam 30/70/120/180/250 m with its 60 m footprint.
    """

    name = "mcts"

    def __init__(
        self,
        step_fp: Sequence[float] = (0.5, 1.17, 2.0, 3.0, 4.17),
        simulations: int = 1000,
        horizon: int = 5,
        gamma: float = 0.99,
        exploration: float = 4.0,
        blocks_per_footprint: int = 16,
    ) -> None:
        if not step_fp or min(step_fp) <= 0 or simulations < 1 or horizon < 1 or not 0 < gamma <= 1:
            raise ValueError("need positive step_fp, simulations >= 1, horizon >= 1 and 0 < gamma <= 1")
        self.step_fp = [float(s) for s in step_fp]
        self.simulations, self.horizon = int(simulations), int(horizon)
        self.gamma, self.exploration = float(gamma), float(exploration)
        super().__init__(blocks_per_footprint)
        self.last: dict[str, float] = {}

    def reset(self, context: MissionContext) -> None:
        super().reset(context)
        unit = context.footprint_unit
        self.moves = np.array([h * s * unit for s in self.step_fp for h in HEADINGS])
        lengths = np.linalg.norm(self.moves, axis=1)
        self.move_costs = flight_time(
            np.zeros(3), np.concatenate([self.moves, np.zeros((len(lengths), 1))], axis=1), context.dynamics
        )

    # ----------------------------------------------------------------- tree helpers
    def _valid(self, xy: tuple[float, float], budget: float) -> list[int]:
        x0, y0, x1, y1 = self.ctx.bounds
        gx = xy[0] + self.moves[:, 0]
        gy = xy[1] + self.moves[:, 1]
        ok = (gx >= x0 - 1e-9) & (gx <= x1 + 1e-9) & (gy >= y0 - 1e-9) & (gy <= y1 + 1e-9) & (self.move_costs <= budget)
        return np.flatnonzero(ok).tolist()

    def _step(self, xy: tuple[float, float], path: tuple, action: int) -> tuple[tuple[float, float], float, float]:
        """(new xy, reward, cost) of taking ``action`` at ``xy`` after the poses ``path``."""
        assert self.objective is not None
        nx, ny = xy[0] + float(self.moves[action, 0]), xy[1] + float(self.moves[action, 1])
        fw, fh = self.ctx.footprint_m
        cell2 = self.objective.cell * self.objective.cell
        extra = 0.0
        for px, py in path:
            dx, dy = fw - abs(px - nx), fh - abs(py - ny)
            if dx > 0 and dy > 0:
                extra += dx * dy / cell2
        cost = float(self.move_costs[action])
        return (nx, ny), self.objective.gain_at(nx, ny, extra) / (cost + STEP_COST_OFFSET_S), cost

    def _rollout(self, node: _Node, rng: np.random.Generator) -> float:
        xy, budget, path, ret, discount = node.xy, node.budget, node.path, 0.0, 1.0
        for _ in range(node.depth, self.horizon):
            valid = self._valid(xy, budget)
            if not valid:
                break
            action = valid[int(rng.integers(len(valid)))]
            xy, reward, cost = self._step(xy, path, action)
            path = (*path, xy)
            budget -= cost
            ret += discount * reward
            discount *= self.gamma
        return ret

    def search(self, start: np.ndarray, budget: float) -> _Node:
        rng = self.ctx.rng
        root = _Node((float(start[0]), float(start[1])), budget, 0, (), 0.0)
        low, high = math.inf, -math.inf
        for _ in range(self.simulations):
            node, trail = root, [root]
            # selection
            while node.depth < self.horizon:
                if node.untried is None:
                    node.untried = self._valid(node.xy, node.budget)
                    rng.shuffle(node.untried)
                if node.untried or not node.children:
                    break
                log_n = math.log(max(node.visits, 1))
                span = high - low if high > low else 1.0
                best, best_score = None, -math.inf
                for child in node.children.values():
                    q = (child.value / child.visits - low) / span if child.visits else 1.0
                    score = q + self.exploration * math.sqrt(log_n / max(child.visits, 1))
                    if score > best_score:
                        best, best_score = child, score
                node = best  # type: ignore[assignment]
                trail.append(node)
            # expansion
            if node.depth < self.horizon and node.untried:
                action = node.untried.pop()
                xy, reward, cost = self._step(node.xy, node.path, action)
                child = _Node(xy, node.budget - cost, node.depth + 1, (*node.path, xy), reward)
                node.children[action] = child
                node = child
                trail.append(node)
            # rollout and backup: a node's value is the return of stepping into it (its reward plus the
            # discounted return after it), so a root child's mean value is the action's estimated worth
            future = self._rollout(node, rng)
            for member in reversed(trail):
                future = member.parent_reward + self.gamma * future
                member.visits += 1
                member.value += future
                if member is not root:
                    mean = member.value / member.visits
                    low, high = min(low, mean), max(high, mean)
        return root

    def next_pose(self, state: PlannerState) -> np.ndarray | None:
        self.objective_for(state)
        root = self.search(np.asarray(state.pose, float), state.budget_s)
        if not root.children:
            return None
        _, child = max(root.children.items(), key=lambda kv: (kv[1].value / max(kv[1].visits, 1), -kv[0]))
        self.last = {"value": child.value / max(child.visits, 1), "visits": child.visits}
        goal = self.at_altitude(*child.xy)
        return goal if self.cost(state.pose, goal) <= state.budget_s else None
