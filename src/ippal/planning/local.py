"""Local image-based planner (Blum et al. 2019; the paper's "Local" planner)."""

from __future__ import annotations

import numpy as np

from ippal.planning.base import Planner, PlannerState

# (direction in x, y; which strip of the image/footprint: rows or columns, and which end)
EDGES = (((1.0, 0.0), "right"), ((-1.0, 0.0), "left"), ((0.0, 1.0), "bottom"), ((0.0, -1.0), "top"))


def _strip(a: np.ndarray, edge: str, width_frac: float) -> np.ndarray:
    h, w = a.shape[-2:]
    k_w, k_h = max(1, round(w * width_frac)), max(1, round(h * width_frac))
    return {
        "right": a[..., :, w - k_w :],
        "left": a[..., :, :k_w],
        "bottom": a[..., h - k_h :, :],
        "top": a[..., :k_h, :],
    }[edge]


class LocalPlanner(Planner):
    """Step toward the image edge with the highest acquisition value per training count.

    For each of the four edges of the image just taken, the value is the mean acquisition score in an
    ``edge_fp``-wide strip along that edge divided by the mean training count in the same strip of the
    map (the current image is already counted, so counts are >= 1). The UAV moves ``step_fp``
    footprints toward the best edge; a move the bounds would shorten below half a step falls back to
    the next-best edge; an unaffordable one ends the mission.

    Default step: the paper's Potsdam 50 m with its 60 m footprint; ``edge_fp`` is a fraction of it.
    """

    name = "local"

    def __init__(self, step_fp: float = 0.83, edge_fp: float = 0.1) -> None:
        if step_fp <= 0 or not 0 < edge_fp <= 0.5:
            raise ValueError(f"need step_fp > 0 and 0 < edge_fp <= 0.5, got {step_fp}, {edge_fp}")
        self.step_fp, self.edge_fp = float(step_fp), float(edge_fp)

    def edge_values(self, state: PlannerState) -> list[float]:
        scores = state.image_scores
        if scores is None:
            raise ValueError("the local planner needs the acquisition scores of the current image")
        rect = self.ctx.grid.footprint(state.pose[0], state.pose[1], self.ctx.footprint_m)
        counts = state.maps.train_counts[rect.slices].astype(np.float64)
        values = []
        for _, edge in EDGES:
            s = float(_strip(scores, edge, self.edge_fp).mean())
            t = float(_strip(counts, edge, self.edge_fp).mean()) if counts.size else 0.0
            values.append(s / max(t, 1.0))
        return values

    def next_pose(self, state: PlannerState) -> np.ndarray | None:
        values = self.edge_values(state)
        step = self.step_fp * self.ctx.footprint_unit
        for k in np.argsort(values, kind="stable")[::-1]:
            goal = self.clip(state.pose + np.array([*EDGES[k][0], 0.0]) * step)
            if np.linalg.norm(goal[:2] - state.pose[:2]) < 0.5 * step:
                continue
            return goal if self.cost(state.pose, goal) <= state.budget_s else None
        return None
