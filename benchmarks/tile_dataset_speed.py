"""How long does it take to generate the default world and cut the sets?

Times each synthetic world (generation only) and the whole ``tile_dataset`` step (worlds, sets,
pictures, writing) on the default config, in a temporary folder. Prints a Markdown table; results
are recorded in docs/benchmarks.md.

Usage: python benchmarks/tile_dataset_speed.py [--repeat 3] [overrides ...]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from ippal.config.compose import compose, find_project_root
from ippal.config.structured import build
from ippal.pipeline import tile_dataset
from ippal.world.config import DatasetConfig
from ippal.world.sources import build_synthetic


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    root = find_project_root()
    params = compose(args.overrides, root / "conf")
    dataset = build(DatasetConfig, params.dataset, "dataset")
    rows = []
    for label, source in (
        ("flight world", dataset.world.synthetic),
        ("holdout world", dataset.holdout.synthetic if dataset.holdout else None),
        ("pre-training world", dataset.pretrain.synthetic),
    ):
        if source is None:
            continue
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            build_synthetic(source, dataset.seed, label)
            times.append(time.perf_counter() - t)
        w, h = source.size_px
        rows.append((f"generate {label} ({source.style}, {w}x{h} px)", times))
    times = []
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            import contextlib
            import io

            with contextlib.redirect_stdout(io.StringIO()):
                tile_dataset.run(params, Path(tmp))
            times.append(time.perf_counter() - t)
    sets = dataset.sets
    rows.append((f"whole tile_dataset step ({sets.pretrain}+{sets.pretrain_val}+{sets.val}+{sets.test} images)", times))
    print(f"| operation | median s | min s | max s | (n={args.repeat}) |")
    print("|---|---|---|---|---|")
    for name, ts in rows:
        print(f"| {name} | {np.median(ts):.2f} | {min(ts):.2f} | {max(ts):.2f} | |")


if __name__ == "__main__":
    main()
