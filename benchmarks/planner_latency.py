"""Replanning latency and memory of every planner on a paper-scale map.

Paper scale (ISPRS Potsdam in the paper): a 6000 x 6000-cell map at 0.15 m (900 m x 900 m), a 400-cell
(60 m) footprint, 7 classes, 1800 s budget; CMA-ES 45 iterations x population 12 x horizon 5; MCTS
1000 simulations x horizon 5. The map first receives ``--images`` fused training images (random
positions and scores), then each planner makes ``--decisions`` decisions, a new image being fused
before each one as in a mission. Prints a Markdown table: median and worst decision within a mission,
the first decision of a mission (it builds the objective's block sums from the whole map), the
planner's peak extra memory (tracemalloc, over ``--traced`` extra decisions: tracing slows every
allocation, so timed decisions are not traced) and the process's peak resident memory.

Usage: python benchmarks/planner_latency.py [--cells 6000] [--decisions 20] [--planners local frontier ...]
Results are recorded in docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc

import numpy as np

from ippal.mapping.grid import Grid
from ippal.mapping.terrain import Observation, TerrainMap
from ippal.planning.base import MissionContext, PlannerState
from ippal.planning.cmaes_planner import CMAESPlanner
from ippal.planning.coverage import CoveragePlanner
from ippal.planning.frontier import FrontierPlanner
from ippal.planning.local import LocalPlanner
from ippal.planning.mcts import MCTSPlanner
from ippal.planning.random_walk import GlobalRandomWalk, LocalRandomWalk
from ippal.uav.flight import DynamicsConfig

PLANNERS = {
    "coverage": CoveragePlanner,
    "local_random": LocalRandomWalk,
    "global_random": GlobalRandomWalk,
    "local": LocalPlanner,
    "frontier": FrontierPlanner,
    "cmaes": lambda: CMAESPlanner(horizon=5, popsize=12, maxiter=45),
    "mcts": lambda: MCTSPlanner(simulations=1000, horizon=5),
}


def random_observation(
    grid: Grid, num_classes: int, rng: np.random.Generator, footprint_m: float, pose: np.ndarray | None = None
) -> tuple[np.ndarray, Observation]:
    """A training image at ``pose`` (or a random pose): Dirichlet class probabilities (K, h, w), contiguous
    as a network returns them, and an uncertainty layer of random scale; also used by map_update.py."""
    half = footprint_m / 2
    if pose is None:
        pose = np.array(
            [
                rng.uniform(half, grid.width * grid.cell_m - half),
                rng.uniform(half, grid.height * grid.cell_m - half),
                30.0,
            ]
        )
    rect = grid.footprint(pose[0], pose[1], (footprint_m, footprint_m))
    n = rect.width
    probs = np.ascontiguousarray(rng.dirichlet(np.ones(num_classes), size=(n, n)).transpose(2, 0, 1), np.float32)
    scores = (rng.random((n, n)) * rng.random()).astype(np.float32)
    return pose, Observation(rect, probs, {"uncertainty": scores}, training=True)


def fuse_random(
    tmap: TerrainMap, rng: np.random.Generator, footprint_m: float, cell: float, pose: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    pose, obs = random_observation(tmap.grid, tmap.num_classes, rng, footprint_m, pose)
    tmap.fuse(obs)
    return pose, obs.scores["uncertainty"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=6000)
    parser.add_argument("--cell-m", type=float, default=0.15)
    parser.add_argument("--footprint-cells", type=int, default=400)
    parser.add_argument("--classes", type=int, default=7)
    parser.add_argument("--images", type=int, default=150)
    parser.add_argument("--decisions", type=int, default=20)
    parser.add_argument("--traced", type=int, default=3, help="extra decisions measured for memory")
    parser.add_argument("--planners", nargs="*", default=list(PLANNERS))
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    cell = args.cell_m
    fp = args.footprint_cells * cell
    grid = Grid(cell, args.cells, args.cells)
    started = time.perf_counter()
    tmap = TerrainMap(grid, args.classes)
    for _ in range(args.images):
        fuse_random(tmap, rng, fp, cell)
    setup = time.perf_counter() - started
    size = args.cells * cell
    bounds = (fp / 2, fp / 2, size - fp / 2, size - fp / 2)
    print(
        f"map {args.cells} x {args.cells} cells ({size:.0f} m at {cell} m), footprint {args.footprint_cells} cells, "
        f"{args.classes} classes, {args.images} images fused in {setup:.1f} s; {args.decisions} decisions each\n"
    )
    print("| planner | median ms | worst ms | mission start ms | planner peak extra MiB | process peak RSS MiB |")
    print("|---|---|---|---|---|---|")
    for name in args.planners:
        planner = PLANNERS[name]()
        ctx = MissionContext(bounds, 30.0, (fp, fp), DynamicsConfig(), grid, 1800.0, 0, np.random.default_rng(1))
        pose = np.array([bounds[0], bounds[1], 30.0])
        budget = 1800.0
        times, starts, peaks = [], [], []
        fresh = True
        # Timed decisions first (no tracing: tracemalloc slows every allocation), then a few traced ones.
        for step in range(args.decisions + args.traced):
            if fresh:
                planner.reset(ctx)
                budget = 1800.0
            _, scores = fuse_random(tmap, rng, fp, cell, pose)
            state = PlannerState(pose, budget, tmap, "uncertainty", 0.1, scores, step)
            traced = step >= args.decisions
            if traced:
                tracemalloc.start()
            t = time.perf_counter()
            goal = planner.next_pose(state)
            elapsed = (time.perf_counter() - t) * 1000
            if traced:
                peaks.append(tracemalloc.get_traced_memory()[1] / 2**20)
                tracemalloc.stop()
            else:
                (starts if fresh else times).append(elapsed)
            fresh = goal is None
            if goal is not None:
                budget -= float(planner.cost(pose, goal))
                pose = goal
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(
            f"| {name} | {np.median(times):.2f} | {max(times):.2f} | {max(starts):.1f} "
            f"| {max(peaks):.1f} | {rss:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
