"""What each sparse annotator asks for at the default budget, and how long choosing takes (issue 13).

For one mission of a finished run (read only; its collected images and in-flight predictions), prints a
Markdown table: per annotator (default settings), the mean requested pixels and clicks per image and the
milliseconds per image to choose them (wall clock, one pass; the run's machine load applies).

Usage: python benchmarks/annotator_requests.py ROOT [--mission 3]
(ROOT: the project folder of a finished run). Results: docs/labelling.md.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ippal.core.imageset import ImageSet
from ippal.labelling.annotators import ImpurityPixels, RandomPixels, Superpixels, UncertainPixels
from ippal.mission.predictions import MissionPredictions


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("root", type=Path)
    parser.add_argument("--mission", type=int, default=3)
    args = parser.parse_args()
    folder = args.root / "data" / "missions" / f"mission_{args.mission:02d}"
    collected = ImageSet.load(folder / "collected")
    predictions = MissionPredictions.load(folder / "predictions")
    h, w = collected.image_size
    print(f"Mission {args.mission} of {args.root}: {len(collected)} images of {w} x {h} px\n")
    print("| annotator | pixels per image | clicks per image | ms per image |")
    print("|---|---|---|---|")
    for annotator in (RandomPixels(), UncertainPixels(), ImpurityPixels(), Superpixels()):
        started = time.perf_counter()
        requests = [
            annotator.request(collected.images[k], predictions[k], np.random.default_rng(k))
            for k in range(len(collected))
        ]
        ms = (time.perf_counter() - started) * 1000 / len(collected)
        pixels = np.mean([r.pixels for r in requests])
        clicks = np.mean([r.clicks for r in requests])
        print(f"| {type(annotator).__name__} | {pixels:.1f} | {clicks:.2f} | {ms:.1f} |")


if __name__ == "__main__":
    main()
