"""Terrain-map update time and memory at paper scale, and the accumulated error of each log-odds dtype.

Paper scale (ISPRS Potsdam): a 6000 x 6000-cell map at 0.15 m, 7 classes, one 400 x 400-cell image per
update (a 7 x 400 x 400 probability prediction and one acquisition score layer, as the network returns
them). ``--images`` images at random footprints (seeded, the generator of planner_latency.py) are
fused into a fresh map, for each variant:

* ``before``: the dense map of the previous implementation (reproduced below: full (K, H, W) float32
  log-odds allocated up front, int32 counts, temporaries for every operation);
* ``tiled``: the current :class:`~ippal.mapping.terrain.TerrainMap` (the default);
* ``tiled-f16``: the same with ``mapping.logodds_dtype: float16``.

Each variant runs in its own process (so that its peak resident memory is its own), twice: once for
the total time per fuse, once with timers around the components (their sum is a little above the
total). Times are wall clock and the thread's CPU time (user + system, page faults included): on a
machine shared with other work the CPU time is the steadier figure. Also timed: what a planner reads
from the map at mission start (the objective's block sums over the whole map, ``planning/objective.py``).
A second table fuses ``--accuracy-images`` confident
predictions into a smaller map and compares each dtype with a float64 accumulation of the same inputs.

Usage: python benchmarks/map_update.py [--images 200] [--variants before tiled tiled-f16] [--tile 128]
Results are recorded in docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ippal.mapping import terrain
from ippal.mapping.grid import CellRect, Grid
from ippal.mapping.terrain import PROB_CLIP, Observation, TerrainMap, logit, resample_to_cells
from ippal.planning.objective import Objective

sys.path.insert(0, str(Path(__file__).resolve().parent))
from planner_latency import random_observation

VARIANTS = ("before", "tiled", "tiled-f16")
UNOBSERVED_PRIOR = 0.1


class DenseBefore:
    """The terrain map as it was before tiling (same fusion rules, dense layers, the old operations)."""

    def __init__(self, grid: Grid, num_classes: int, score_names: tuple[str, ...] = ("uncertainty",)) -> None:
        self.grid = grid
        self.num_classes = num_classes
        self.prior_logodds = float(logit(1.0 / num_classes))
        self.logodds = np.full((num_classes, *grid.shape), self.prior_logodds, np.float32)
        self.means = {name: np.zeros(grid.shape, np.float32) for name in score_names}
        self.hits = np.zeros(grid.shape, np.int32)
        self.train_counts = np.zeros(grid.shape, np.int32)
        self.updates: list[CellRect] = []
        self.timer: dict[str, float] | None = None

    def _lap(self, name: str, start: float) -> float:
        now = time.thread_time()
        if self.timer is not None:
            self.timer[name] = self.timer.get(name, 0.0) + now - start
        return now

    def fuse(self, obs: Observation) -> None:
        rect = obs.rect
        rows, cols = rect.slices
        self.updates.append(rect)
        t = time.thread_time()
        probs = np.stack([resample_to_cells(v, rect) for v in obs.probs])
        t = self._lap("resample", t)
        probs = np.clip(probs, PROB_CLIP, 1.0 - PROB_CLIP)
        self.logodds[:, rows, cols] += logit(probs) - self.prior_logodds
        t = self._lap("log-odds", t)
        self.hits[rows, cols] += 1
        t = self._lap("counts", t)
        hits = self.hits[rows, cols].astype(np.float32)
        for name, values in obs.scores.items():
            z = resample_to_cells(values, rect)
            mean = self.means[name][rows, cols]
            mean += (z - mean) / hits
        t = self._lap("running mean", t)
        if obs.training:
            self.train_counts[rows, cols] += 1
        self._lap("counts", t)

    def nbytes(self) -> dict[str, int]:
        sizes = {"logodds": self.logodds.nbytes, "hits": self.hits.nbytes, "train_counts": self.train_counts.nbytes}
        sizes.update({f"means.{name}": layer.nbytes for name, layer in self.means.items()})
        return sizes


def build(variant: str, grid: Grid, classes: int, tile: int) -> DenseBefore | TerrainMap:
    if variant == "before":
        return DenseBefore(grid, classes)
    return TerrainMap(grid, classes, logodds_dtype="float16" if variant == "tiled-f16" else "float32", tile_cells=tile)


def timed(fn: Callable, timer: dict[str, float], name: str) -> Callable:
    def wrapper(*args, **kwargs):
        start = time.thread_time()
        try:
            return fn(*args, **kwargs)
        finally:
            timer[name] = timer.get(name, 0.0) + time.thread_time() - start

    return wrapper


def instrument(tmap: DenseBefore | TerrainMap, timer: dict[str, float]) -> None:
    """Timers around the components of ``fuse`` (the running mean is the remainder for the tiled map)."""
    if isinstance(tmap, DenseBefore):
        tmap.timer = timer
        return
    terrain.resample_to_cells = timed(terrain.resample_to_cells, timer, "resample")
    terrain.increment_counts = timed(terrain.increment_counts, timer, "counts")
    tmap._fuse_logodds = timed(tmap._fuse_logodds, timer, "log-odds")
    tmap.logodds._tile = timed(tmap.logodds._tile, timer, "tile allocation")


def run_variant(args: argparse.Namespace) -> dict:
    """Fuse the seeded image sequence into a fresh map of ``args.run``; returns the measurements."""
    rss_start = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    grid = Grid(args.cell_m, args.cells, args.cells)
    start = time.thread_time()
    tmap = build(args.run, grid, args.classes, args.tile)
    construct_ms = (time.thread_time() - start) * 1000
    timer: dict[str, float] = {}
    if args.components:
        instrument(tmap, timer)
    rng = np.random.default_rng(args.seed)
    fp = args.footprint_cells * args.cell_m
    times, cpu, no_new_tile = [], [], []

    def tiles() -> int:
        return tmap.logodds.tiles_allocated if isinstance(tmap, TerrainMap) else 0

    for _ in range(args.images):
        _, obs = random_observation(grid, args.classes, rng, fp)
        allocated = tiles()
        start, start_cpu = time.perf_counter(), time.thread_time()
        tmap.fuse(obs)
        cpu.append((time.thread_time() - start_cpu) * 1000)
        times.append((time.perf_counter() - start) * 1000)
        if tiles() == allocated:
            no_new_tile.append(cpu[-1])
    reads = []
    for _ in range(3):
        start = time.thread_time()
        Objective(tmap, "uncertainty", UNOBSERVED_PRIOR, (fp, fp))
        reads.append((time.thread_time() - start) * 1000)
    sizes = tmap.nbytes()
    observed = int(np.count_nonzero(tmap.hits))
    result = {
        "variant": args.run,
        "construct_ms": construct_ms,
        "median_ms": float(np.median(times)),
        "mean_ms": float(np.mean(times)),
        "worst_ms": float(np.max(times)),
        "cpu_median_ms": float(np.median(cpu)),
        "cpu_mean_ms": float(np.mean(cpu)),
        "cpu_worst_ms": float(np.max(cpu)),
        "cpu_no_new_tile_ms": float(np.median(no_new_tile)) if no_new_tile else float("nan"),
        "no_new_tile": len(no_new_tile),
        "mission_start_ms": float(np.median(reads)),
        "bytes": sizes,
        "observed": observed,
        "cells": grid.width * grid.height,
        "rss_start_mib": rss_start,
        "rss_peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "components_ms": {k: v * 1000 / args.images for k, v in timer.items()},
    }
    if isinstance(tmap, TerrainMap):
        result["tiles"] = tmap.logodds.tiles_allocated
        result["tiles_total"] = tmap.logodds.tiles_y * tmap.logodds.tiles_x
    return result


def confident_predictions(rng: np.random.Generator, truth: np.ndarray, classes: int) -> np.ndarray:
    """(K, h, w) float32 softmax of noisy logits favouring each cell's true class by 0-4 nats."""
    h, w = truth.shape
    logits = rng.normal(0.0, 1.5, (classes, h, w))
    logits[truth, np.arange(h)[:, None], np.arange(w)] += rng.uniform(0.0, 4.0)
    p = np.exp(logits - logits.max(axis=0))
    return (p / p.sum(axis=0)).astype(np.float32)


def accuracy(args: argparse.Namespace) -> tuple[list[tuple[str, dict[str, float]]], dict[str, float]]:
    """Errors of the float32 and float16 log-odds (and of float32 written as float16) against float64."""
    n, fp, k = args.accuracy_cells, args.accuracy_footprint, args.classes
    rng = np.random.default_rng(args.seed + 1)
    truth = np.kron(rng.integers(0, k, (-(-n // 16), -(-n // 16))), np.ones((16, 16), np.int64))[:n, :n]
    grid = Grid(1.0, n, n)
    maps = {d: TerrainMap(grid, k, logodds_dtype=d, tile_cells=args.tile) for d in ("float32", "float16")}
    l0 = float(logit(1.0 / k))
    reference = np.full((k, n, n), l0, np.float64)
    for _ in range(args.accuracy_images):
        x, y = (int(v) for v in rng.integers(0, n - fp + 1, 2))
        rect = CellRect(x, y, x + fp, y + fp)
        probs = confident_predictions(rng, truth[rect.slices], k)
        obs = Observation(rect, probs, {"uncertainty": np.zeros((fp, fp), np.float32)}, True)
        for tmap in maps.values():
            tmap.fuse(obs)
        q = np.clip(probs, np.float32(PROB_CLIP), np.float32(1 - PROB_CLIP)).astype(np.float64)
        reference[:, rect.y0 : rect.y1, rect.x0 : rect.x1] += np.log(q) - np.log1p(-q) - l0
    hits = maps["float32"].hits
    observed = hits > 0
    ref_p = 1.0 / (1.0 + np.exp(-reference))
    ref_class = reference.argmax(axis=0)
    rows = []
    candidates = {
        "float32 (default)": maps["float32"].logodds.to_array(),
        "float16 (option)": maps["float16"].logodds.to_array(),
        "float32 map saved as float16 (store_dtype)": maps["float32"].logodds.to_array().astype(np.float16),
    }
    for name, values in candidates.items():
        err = np.abs(values.astype(np.float64) - reference)[:, observed]
        scale = np.maximum(1.0, np.abs(reference[:, observed]))
        p = 1.0 / (1.0 + np.exp(-values.astype(np.float64)))
        rows.append(
            (
                name,
                {
                    "max error of l": float(err.max()),
                    "median error of l": float(np.median(err)),
                    "max error / max(1, abs(l))": float((err / scale).max()),
                    "max error of sigmoid(l)": float(np.abs(p - ref_p)[:, observed].max()),
                    "argmax differs (share of observed cells)": float(
                        np.mean(values.argmax(axis=0)[observed] != ref_class[observed])
                    ),
                },
            )
        )
    stats = {"max updates": int(hits.max()), "median updates": float(np.median(hits[observed]))}
    stats["max abs l"] = float(np.abs(reference).max())
    return rows, stats


def child(args: argparse.Namespace, variant: str, components: bool) -> dict:
    command = [sys.executable, __file__, "--run", variant, *sys.argv[1:]]
    if components:
        command.append("--components")
    out = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def table(results: list[dict], components: list[dict], mib: float = 2**20) -> None:
    names = {"before": "before (dense)", "tiled": "tiled float32 (default)", "tiled-f16": "tiled, float16 log-odds"}
    print("| | " + " | ".join(names[r["variant"]] for r in results) + " |")
    print("|---" * (len(results) + 1) + "|")

    def row(label: str, cells: list[str]) -> None:
        print(f"| {label} | " + " | ".join(cells) + " |")

    row("median ms per fuse (wall)", [f"{r['median_ms']:.2f}" for r in results])
    row("median ms per fuse (CPU)", [f"{r['cpu_median_ms']:.2f}" for r in results])
    row(
        "median CPU ms of fuses that allocated no tile (how many)",
        [f"{r['cpu_no_new_tile_ms']:.2f} ({r['no_new_tile']})" for r in results],
    )
    row("mean ms per fuse (wall / CPU)", [f"{r['mean_ms']:.2f} / {r['cpu_mean_ms']:.2f}" for r in results])
    row("worst ms per fuse (wall / CPU)", [f"{r['worst_ms']:.1f} / {r['cpu_worst_ms']:.1f}" for r in results])
    keys = ["resample", "log-odds", "tile allocation", "running mean", "counts"]
    for key in keys:
        cells = []
        for c in components:
            comp = dict(c["components_ms"])
            if c["variant"] != "before":  # the tiled map's running mean is what the other timers leave
                comp["running mean"] = c["cpu_mean_ms"] - sum(v for k, v in comp.items() if k != "tile allocation")
                comp["log-odds"] = comp.get("log-odds", 0.0) - comp.get("tile allocation", 0.0)
            cells.append(f"{comp[key]:.2f}" if key in comp else "-")
        row(f"&nbsp; {key} (mean CPU ms, instrumented run)", cells)
    row("map construction CPU ms", [f"{r['construct_ms']:.0f}" for r in results])
    row("mission start: objective block sums CPU ms", [f"{r['mission_start_ms']:.0f}" for r in results])
    for layer in results[0]["bytes"]:
        row(f"{layer} MiB", [f"{r['bytes'][layer] / mib:.1f}" for r in results])
    row("map layers, total MiB", [f"{sum(r['bytes'].values()) / mib:.1f}" for r in results])
    row("bytes per observed cell", [f"{sum(r['bytes'].values()) / r['observed']:.1f}" for r in results])
    tiles = [f"{r['tiles']} of {r['tiles_total']}" if "tiles" in r else "-" for r in results]
    row("log-odds tiles allocated", tiles)
    row(
        "process peak RSS MiB (before the map)",
        [f"{r['rss_peak_mib']:.0f} ({r['rss_start_mib']:.0f})" for r in results],
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=6000)
    parser.add_argument("--cell-m", type=float, default=0.15)
    parser.add_argument("--footprint-cells", type=int, default=400)
    parser.add_argument("--classes", type=int, default=7)
    parser.add_argument("--images", type=int, default=200)
    parser.add_argument("--tile", type=int, default=terrain.TILE_CELLS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=VARIANTS)
    parser.add_argument("--accuracy-cells", type=int, default=800)
    parser.add_argument("--accuracy-footprint", type=int, default=400)
    parser.add_argument("--accuracy-images", type=int, default=400)
    parser.add_argument("--run", choices=VARIANTS, help=argparse.SUPPRESS)
    parser.add_argument("--components", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.run:
        print(json.dumps(run_variant(args)))
        return
    results = [child(args, v, False) for v in args.variants]
    components = [child(args, v, True) for v in args.variants]
    r = results[0]
    print(
        f"map {args.cells} x {args.cells} cells at {args.cell_m} m, {args.classes} classes, {args.images} images of "
        f"{args.footprint_cells} x {args.footprint_cells} cells at random footprints (seed {args.seed}): "
        f"{r['observed'] / r['cells']:.0%} of the cells observed; tiles of {args.tile} cells\n"
    )
    table(results, components)
    rows, stats = accuracy(args)
    print(
        f"\nAccumulated error against float64: {args.accuracy_images} confident predictions at random "
        f"{args.accuracy_footprint}-cell footprints on a {args.accuracy_cells}-cell map "
        f"({stats['median updates']:.0f} updates per observed cell in the median, {stats['max updates']} at most; "
        f"abs(l) up to {stats['max abs l']:.0f})\n"
    )
    keys = list(rows[0][1])
    print("| log-odds | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for name, values in rows:
        print(f"| {name} | " + " | ".join(f"{values[k]:.2g}" for k in keys) + " |")


if __name__ == "__main__":
    main()
