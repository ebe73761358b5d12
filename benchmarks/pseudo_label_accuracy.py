"""How accurate are pseudo labels from the terrain map, per threshold (issue 13)?

For missions of a finished run (read only) prints a Markdown table: per mission, the pixel accuracy of
the network's in-flight prediction of the collected images and of the map's most probable class under
each pixel (:func:`ippal.labelling.pseudo.project_map`), then for a grid of the two candidate tests of
``labelling.pseudo_labels`` (``min_probability`` on the map's normalised class posterior,
``max_score_quantile`` on its acquisition layer; ``-`` = no score test) the share of the images' pixels
that pass and the accuracy of the map's class on them, against the world's ground truth. A last row
per mission gives, for comparison, the network's own least-entropic 20 % of pixels (not a map test).

Usage: python benchmarks/pseudo_label_accuracy.py ROOT [--missions 0 2 4]
(ROOT: the project folder of a finished run, holding params.yaml and data/). Results: docs/labelling.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from ippal.core.imageset import ImageSet
from ippal.labelling.oracle import world_labels
from ippal.labelling.pseudo import project_map, score_threshold
from ippal.mapping.terrain import TerrainMap
from ippal.mission.predictions import MissionPredictions
from ippal.uav.camera import Camera, CameraConfig
from ippal.world.world import World

PROBABILITIES = (0.5, 0.9, 0.99)
QUANTILES = (None, 0.5, 0.2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("root", type=Path)
    parser.add_argument("--missions", type=int, nargs="+", default=[0, 2, 4])
    args = parser.parse_args()
    params = OmegaConf.load(args.root / "params.yaml")
    camera = Camera(CameraConfig(**OmegaConf.to_container(params.uav.camera)))
    world = World.load(args.root / "data" / "world")
    head = "| mission | test | pixels passing | accuracy |"
    lines = [head, "|---|---|---|---|"]
    for i in args.missions:
        folder = args.root / "data" / "missions" / f"mission_{i:02d}"
        tmap = TerrainMap.load(folder / "maps")
        collected = ImageSet.load(folder / "collected")
        truth = world_labels(collected, world, camera)
        predictions = MissionPredictions.load(folder / "predictions")
        layer = sorted(tmap.means)[0]
        view = project_map(tmap, layer, collected.poses, camera.footprint_size_m(), collected.image_size)
        classes, confidence = view.probs.argmax(axis=1), view.probs.max(axis=1)
        lines.append(f"| {i} | network prediction | 100 % | {(predictions.classes == truth).mean():.3f} |")
        lines.append(f"| {i} | map's class | 100 % | {(classes == truth).mean():.3f} |")
        for q in QUANTILES:
            threshold = score_threshold(tmap, layer, q)
            for p in PROBABILITIES:
                passing = view.observed & (confidence >= p) & (view.scores <= threshold)
                accuracy = (classes[passing] == truth[passing]).mean() if passing.any() else float("nan")
                score = "-" if q is None else f"{layer} <= q{q}"
                lines.append(f"| {i} | p >= {p}, {score} | {passing.mean():.1%} | {accuracy:.3f} |")
        low = predictions.entropy <= np.quantile(predictions.entropy, 0.2)
        lines.append(
            f"| {i} | network entropy <= q0.2 (not a map test) | 20.0 % | "
            f"{(predictions.classes[low] == truth[low]).mean():.3f} |"
        )
    print(f"Run: {args.root} (acquisition layer of its maps: {layer})\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
