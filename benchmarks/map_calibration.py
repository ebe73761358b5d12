"""Why is the fused terrain map over-confident? Its calibration against the network's, by fusion rule and hits.

The labelling study's pseudo labels pass a fused class probability of 0.9 and yet only 78-93 % of them are
right (docs/labelling.md). The map fuses every image of a cell as an independent observation: each adds
``logit(p_c) - logit(1/K)`` to class c's log-odds (eq. 4), so n views of a cell by one network, with
errors that repeat from view to view, compound into a confidence that n independent sensors would earn.
This measures, for missions of a finished run (read only), on every pixel of the mission's collected
images against the world's ground truth:

``network``            the network's own prediction of the pixel's image (one observation; the images
                       are predicted again with the mission's model and inference, so MC-dropout draws
                       differ from the flight's: the agreement of the classes is printed)
``map``                the mission's stored map under the pixel (``maps/``: the informed prior, i.e. every
                       earlier labelled image re-fused, then the mission's images), per hit count too
``collected, sum``     a map fused from the collected images alone, with the map's rule (the control for
                       the prior and for the images the mission mapped but did not collect)
``collected, mean lo`` the same log-odds averaged instead of summed: ``l0 + (l - l0) / hits``
``collected, mean p``  the per-cell mean of the images' class probabilities

For each: the mean confidence (max class probability; for maps the normalised posterior of
:func:`ippal.labelling.pseudo.project_map`), the accuracy of the most probable class, the expected
calibration error (15 equal bins), and the share, mean confidence and accuracy of the pixels at
confidence >= 0.9 (the pseudo labels' ``min_probability``). If summing is the cause, ``collected, sum`` is
over-confident like ``map``, more so with more hits, and the two means are as calibrated as ``network``;
if the network is, ``network`` is as over-confident as ``map``.

Usage: python benchmarks/map_calibration.py ROOT [--missions 0 4 9] [--json OUT]
(ROOT: the project folder of a finished run, holding params.yaml and data/). Results: docs/labelling.md.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from pathlib import Path

import numpy as np

CONFIDENT = 0.9
ECE_BINS = 15
HIT_BINS = ((1, 1), (2, 3), (4, 7), (8, 15), (16, None))
"""(lowest, highest or None) hits of a cell, inclusive."""
BATCH = 16

logger = logging.getLogger("map_calibration")


def calibration(confidence: np.ndarray, correct: np.ndarray) -> dict:
    """Mean confidence, accuracy, ECE (:data:`ECE_BINS` equal-width bins over [0, 1]) and the share and
    accuracy of the pixels at confidence >= :data:`CONFIDENT`; ``confidence`` float and ``correct``
    bool arrays of one shape (the pixels that count)."""
    confidence, correct = confidence.ravel().astype(np.float64), correct.ravel()
    n = confidence.size
    if n == 0:
        return {"pixels": 0}
    bins = np.minimum((confidence * ECE_BINS).astype(np.int64), ECE_BINS - 1)
    conf_sum = np.bincount(bins, confidence, ECE_BINS)
    hit_sum = np.bincount(bins, correct.astype(np.float64), ECE_BINS)
    ece = float(np.abs(conf_sum - hit_sum).sum() / n)
    confident = confidence >= CONFIDENT
    return {
        "pixels": int(n),
        "confidence": float(confidence.mean()),
        "accuracy": float(correct.mean()),
        "ece": ece,
        "confident_share": float(confident.mean()),
        "confident_confidence": float(confidence[confident].mean()) if confident.any() else None,
        "confident_accuracy": float(correct[confident].mean()) if confident.any() else None,
    }


def normalised(logodds: np.ndarray) -> np.ndarray:
    """(K, ...) normalised class posterior ``s_c / sum_k s_k``, ``s = sigmoid(logodds)`` (as the pseudo labels)."""
    s = 1.0 / (1.0 + np.exp(-logodds.astype(np.float32)))
    return s / s.sum(axis=0, keepdims=True)


def under_pixels(layer: np.ndarray, poses: np.ndarray, footprint_m, image_size, cell_m: float) -> np.ndarray:
    """``layer`` (..., H, W) of the grid looked up under every pixel of images at ``poses`` (N, 3):
    (N, ..., h, w), the cell under each pixel centre (:func:`ippal.labelling.pseudo.pixel_cells`)."""
    from ippal.labelling.pseudo import pixel_cells

    out = []
    for pose in poses:
        rows, cols = pixel_cells(pose, footprint_m, image_size, cell_m, layer.shape[-2:])
        out.append(layer[..., rows[:, None], cols[None, :]])
    return np.stack(out)


def fused_collected(probs: np.ndarray, poses: np.ndarray, grid, footprint_m) -> tuple[np.ndarray, ...]:
    """Maps of the collected images alone: (log-odds (K, H, W) summed as the map does, their per-cell mean
    ``l0 + (l - l0) / hits``, the per-cell mean of the probabilities (K, H, W), hits (H, W)).
    ``probs`` (N, K, h, w): each image's class probabilities."""
    from ippal.mapping.terrain import Observation, TerrainMap, resample_to_cells

    k = probs.shape[1]
    tmap = TerrainMap(grid, k, ())
    prob_sum = np.zeros((k, *grid.shape), np.float64)
    for p, pose in zip(probs, poses, strict=True):
        rect = grid.footprint(pose[0], pose[1], footprint_m)
        tmap.fuse(Observation(rect, p, {}, training=True))
        rows, cols = rect.slices
        prob_sum[:, rows, cols] += resample_to_cells(p, rect)
    hits = tmap.hits.astype(np.float64)
    summed = tmap.logodds.to_array(np.float32)
    seen = np.maximum(hits, 1.0)
    mean_logodds = (tmap.prior_logodds + (summed - tmap.prior_logodds) / seen).astype(np.float32)
    mean_probs = (prob_sum / seen).astype(np.float32)
    return summed, mean_logodds, mean_probs, tmap.hits


def predicted_again(root: Path, params, iteration: int, images: np.ndarray, classes: list[str]) -> np.ndarray:
    """(N, K, h, w) float32 class probabilities of ``images`` by mission ``iteration``'s model and inference."""
    from ippal.config.params import section
    from ippal.core.seeding import derive_seed
    from ippal.learning.models import load_checkpoint
    from ippal.mission.perception import Perception
    from ippal.pipeline.common import inference_config, network_spec
    from ippal.pipeline.layout import Layout
    from ippal.pipeline.mission import build_acquisition

    layout = Layout(root)
    checkpoint = load_checkpoint(layout.model(iteration) / "model.pt", network_spec(params), classes)
    seed = derive_seed(int(section(params, "seed")), "map_calibration", iteration)
    perception = Perception(checkpoint, inference_config(params), build_acquisition(params), seed)
    out = []
    for start in range(0, len(images), BATCH):
        out += [p.probs for p in perception.observe(images[start : start + BATCH])]
    return np.stack(out).astype(np.float32)


def measure_mission(root: Path, params, iteration: int) -> dict:
    """The calibration rows of one mission (see the module docstring)."""
    from omegaconf import OmegaConf

    from ippal.core.imageset import ImageSet
    from ippal.labelling.oracle import world_labels
    from ippal.mapping.grid import Grid
    from ippal.mapping.terrain import TerrainMap
    from ippal.mission.predictions import MissionPredictions
    from ippal.pipeline.layout import Layout
    from ippal.uav.camera import Camera, CameraConfig
    from ippal.world.world import World

    layout = Layout(root)
    folder = layout.mission(iteration)
    maps = folder / "maps"
    if not (maps.is_dir() and (folder / "collected").is_dir()):
        sys.exit(f"{folder}: no maps/ or collected/ (a finished mission of a run that keeps its maps is needed)")
    world = World.load(layout.world)
    camera = Camera(CameraConfig(**OmegaConf.to_container(params.uav.camera)))
    collected = ImageSet.load(folder / "collected")
    truth = world_labels(collected, world, camera)
    valid = truth != world.classes.ignore_index
    poses, footprint, size = collected.poses, camera.footprint_size_m(), collected.image_size

    probs = predicted_again(root, params, iteration, collected.images, list(world.classes.names))
    flight = MissionPredictions.load(folder / "predictions").classes
    rows: dict[str, dict] = {}
    network_classes = probs.argmax(axis=1)
    rows["network"] = calibration(probs.max(axis=1)[valid], (network_classes == truth)[valid])

    tmap = TerrainMap.load(maps)
    cell_m = tmap.grid.cell_m
    stored = normalised(tmap.logodds.to_array(np.float32))
    stored_view = under_pixels(stored, poses, footprint, size, cell_m)  # (N, K, h, w)
    stored_hits = under_pixels(tmap.hits, poses, footprint, size, cell_m)
    rows["map"] = calibration(stored_view.max(axis=1)[valid], (stored_view.argmax(axis=1) == truth)[valid])

    grid = Grid.for_world(world.size_m, cell_m)
    summed, mean_logodds, mean_probs, hits = fused_collected(probs, poses, grid, footprint)
    views = {
        "collected, sum": under_pixels(normalised(summed), poses, footprint, size, cell_m),
        "collected, mean lo": under_pixels(normalised(mean_logodds), poses, footprint, size, cell_m),
        "collected, mean p": under_pixels(mean_probs, poses, footprint, size, cell_m),
    }
    for name, view in views.items():
        rows[name] = calibration(view.max(axis=1)[valid], (view.argmax(axis=1) == truth)[valid])
    collected_hits = under_pixels(hits, poses, footprint, size, cell_m)
    if bool(params.labelling.pseudo_labels.enabled):
        rows.update(_pseudo_rows(params, layout, iteration, tmap, collected, footprint, truth, valid))

    by_hits: dict[str, list[dict]] = {"map": [], "collected, sum": [], "network": []}
    for low, high in HIT_BINS:
        label = f"{low}" if low == high else (f"{low}-{high}" if high is not None else f">= {low}")
        for name, view, counts in (
            ("map", stored_view, stored_hits),
            ("collected, sum", views["collected, sum"], collected_hits),
            ("network", probs, collected_hits),  # the network on the same pixels as the row above
        ):
            inside = valid & (counts >= low) & (counts <= (high if high is not None else np.iinfo(np.int64).max))
            row = calibration(view.max(axis=1)[inside], (view.argmax(axis=1) == truth)[inside])
            by_hits[name].append({"hits": label, "share": float(inside.sum() / valid.sum()), **row})
    return {
        "mission": iteration,
        "images": len(collected),
        "earlier_images": len(ImageSet.load(layout.labelled(iteration - 1))),
        "flight_agreement": float((network_classes == flight).mean()),
        "rows": rows,
        "by_hits": by_hits,
    }


def _pseudo_rows(params, layout, iteration: int, tmap, collected, footprint, truth, valid) -> dict[str, dict]:
    """:func:`pseudo_rows` of a run with pseudo labels: its config and the mission's labelled images read."""
    from omegaconf import OmegaConf

    from ippal.core.imageset import ImageSet
    from ippal.labelling.pseudo import PseudoLabelConfig

    cfg = PseudoLabelConfig(**OmegaConf.to_container(params.labelling.pseudo_labels))
    labelled = ImageSet.load(layout.labelled(iteration), require_labels=True)
    n = len(collected)  # the mission's images are the last n of its labelled set
    pseudo = None if labelled.pseudo_labels is None else labelled.pseudo_labels[-n:]
    ignore = int(labelled.meta["classes"].get("ignore_index", 255))
    return pseudo_rows(tmap, collected.poses, footprint, cfg, labelled.labels[-n:], pseudo, ignore, truth, valid)


def pseudo_rows(
    tmap,
    poses: np.ndarray,
    footprint_m: tuple[float, float],
    cfg,
    labels: np.ndarray,
    pseudo: np.ndarray | None,
    ignore_index: int,
    truth: np.ndarray,
    valid: np.ndarray,
) -> dict[str, dict]:
    """The stored map's calibration on the pixels that pass the pseudo-label tests (``map, candidates``:
    confidence and score, no human label) and on those the label stage chose (``map, pseudo labels``:
    the class-balanced draw, read back from the labelled set).

    The map is seen under the pixels as the label stage sees it (:func:`ippal.labelling.pseudo.project_map`
    on the first score layer, the quantile threshold of :func:`~ippal.labelling.pseudo.score_threshold`).
    ``poses`` (N, 3) metres of the mission's N collected images; ``labels`` and ``pseudo`` (N, h, w) uint8
    their human and pseudo labels (``ignore_index`` where none; a human label marks a pixel human-labelled,
    as the stage's request does wherever the truth is not ``ignore_index``); ``truth`` (N, h, w) the
    world's classes, ``valid`` (N, h, w) bool the pixels that count.
    """
    from ippal.labelling.pseudo import candidates, project_map, score_threshold

    layer = sorted(tmap.means)[0]
    view = project_map(tmap, layer, poses, footprint_m, labels.shape[-2:])
    human = labels != ignore_index
    allowed = candidates(view, human, cfg, score_threshold(tmap, layer, cfg.max_score_quantile)) & valid
    confidence, classes = view.probs.max(axis=1), view.probs.argmax(axis=1)
    out = {"map, candidates": calibration(confidence[allowed], (classes == truth)[allowed])}
    if pseudo is not None:
        chosen = (pseudo != ignore_index) & valid
        out["map, pseudo labels"] = calibration(confidence[chosen], (pseudo == truth)[chosen])
    return out


def _fmt(value, spec: str) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else format(value, spec)


def tables(results: list[dict]) -> str:
    """The Markdown tables of :func:`measure_mission`'s results."""
    lines = [
        "| mission | source | mean confidence | accuracy | ECE | share p >= 0.9 | their mean p | their accuracy |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        for name, row in r["rows"].items():
            cells = [row.get(k) for k in ("confidence", "accuracy", "ece", "confident_share")]
            cells += [row.get("confident_confidence"), row.get("confident_accuracy")]
            formats = (".3f", ".3f", ".3f", ".1%", ".3f", ".3f")
            lines.append(
                f"| {r['mission']} | {name} ({row['pixels']} pixels) | "
                + " | ".join(_fmt(v, f) for v, f in zip(cells, formats, strict=True))
                + " |"
            )
    lines += [
        "",
        "By hits of the pixel's cell (`map`: the stored map's hits; `collected, sum` and `network`: the "
        "collected images' own map):",
        "",
        "| mission | source | hits | share of pixels | mean confidence | accuracy | accuracy at p >= 0.9 |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in results:
        for name, bins in r["by_hits"].items():
            for b in bins:
                if not b["pixels"]:
                    continue
                lines.append(
                    f"| {r['mission']} | {name} | {b['hits']} | {b['share']:.1%} | {_fmt(b['confidence'], '.3f')} | "
                    f"{_fmt(b['accuracy'], '.3f')} | {_fmt(b['confident_accuracy'], '.3f')} |"
                )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    from omegaconf import OmegaConf

    from ippal.pipeline.common import set_threads

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("root", type=Path, help="project folder of a finished run (params.yaml, data/)")
    parser.add_argument("--missions", type=int, nargs="+", default=[0, 4, 9])
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", datefmt="%H:%M:%S")
    if not (args.root / "params.yaml").is_file():
        sys.exit(f"{args.root}: no params.yaml (expected the project folder of a finished run)")
    set_threads()
    params = OmegaConf.load(args.root / "params.yaml")
    results = []
    for i in args.missions:
        results.append(measure_mission(args.root, params, i))
        logger.info("mission %d measured", i)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"root": str(args.root), "missions": results}, indent=2) + "\n")
    print(f"Run: {args.root}\n")
    print(tables(results))


if __name__ == "__main__":
    main()
