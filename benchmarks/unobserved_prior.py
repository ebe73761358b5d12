"""Cost of the relative unobserved prior (``acquisition.prior_quantile``) per decision at paper scale.

A 6000 x 6000-cell map at 0.15 m, a 400-cell footprint, 7 classes. The map first receives ``--images``
fused training images at random poses, then ``--decisions`` decisions each fuse one new image and ask
:class:`ippal.mapping.prior.UnobservedPrior` for the 0.9-quantile (fusion time not included). Compared
with the direct computation, ``np.quantile(means[hits > 0], 0.9)`` over the whole grid, which gives
the same value. Prints a Markdown table: observed cells, the first call of a mission (it scans every
tile once), the median and worst decision, the direct computation's median.

Usage: python benchmarks/unobserved_prior.py [--cells 6000] [--images 150 600] [--decisions 20]
Results are recorded in docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from ippal.mapping.grid import Grid
from ippal.mapping.prior import UnobservedPrior
from ippal.mapping.terrain import TerrainMap

sys.path.insert(0, str(Path(__file__).resolve().parent))
from planner_latency import random_observation

QUANTILE = 0.9


def measure(cells: int, cell_m: float, footprint_cells: int, images: int, decisions: int, seed: int) -> dict:
    grid = Grid(cell_m, cells, cells)
    tmap = TerrainMap(grid, 7)
    rng = np.random.default_rng(seed)
    footprint_m = footprint_cells * cell_m
    for _ in range(images):
        tmap.fuse(random_observation(grid, 7, rng, footprint_m)[1])
    prior = UnobservedPrior(0.1, QUANTILE)
    started = time.perf_counter()
    prior.value(tmap, "uncertainty")
    first_ms = (time.perf_counter() - started) * 1000
    cached, direct = [], []
    for _ in range(decisions):
        tmap.fuse(random_observation(grid, 7, rng, footprint_m)[1])
        started = time.perf_counter()
        value = prior.value(tmap, "uncertainty")
        cached.append((time.perf_counter() - started) * 1000)
        started = time.perf_counter()
        expected = float(np.quantile(tmap.means["uncertainty"][tmap.hits > 0], QUANTILE))
        direct.append((time.perf_counter() - started) * 1000)
        if abs(value - expected) > 1e-6 * max(1.0, abs(expected)):
            raise AssertionError(f"cached quantile {value} differs from the direct {expected}")
    return {
        "images": images + decisions,
        "observed": int((tmap.hits > 0).sum()),
        "first_ms": first_ms,
        "median_ms": float(np.median(cached)),
        "worst_ms": float(np.max(cached)),
        "direct_ms": float(np.median(direct)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=6000)
    parser.add_argument("--cell-m", type=float, default=0.15)
    parser.add_argument("--footprint-cells", type=int, default=400)
    parser.add_argument("--images", type=int, nargs="+", default=[150, 600])
    parser.add_argument("--decisions", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(f"Map {args.cells} x {args.cells} cells, footprint {args.footprint_cells} cells, quantile {QUANTILE}\n")
    print("| images fused | observed cells (M) | first call ms | median ms | worst ms | direct median ms |")
    print("|---|---|---|---|---|---|")
    for images in args.images:
        r = measure(args.cells, args.cell_m, args.footprint_cells, images, args.decisions, args.seed)
        print(
            f"| {r['images']} | {r['observed'] / 1e6:.1f} | {r['first_ms']:.1f} | {r['median_ms']:.1f} | "
            f"{r['worst_ms']:.1f} | {r['direct_ms']:.1f} |"
        )


if __name__ == "__main__":
    main()
