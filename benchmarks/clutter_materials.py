"""Which materials the clutter class holds, per labelled set and in the test set, and which of them each
network finds, and in which districts (the synthetic world only).

On the synthetic world one class, clutter, is three materials: water, soil and clutter objects
(``ippal.world.synthetic.materials``). The re-training spread showed that clutter's test IoU decides the
dips of the default run's learning curve, and that its share of the labelled pixels alone does not decide
it (docs/learning.md, "The default run's dip"). This script measures the material under every clutter
pixel: it generates the run's flight, holdout and pre-training worlds again with each pixel's material id
as its label (the generator's class lookup replaced by the identity; the check below confirms that the
classes of those materials are the run's labels), crops them at every image's recorded pose as the oracle
does, and reports, for model i:

* the labelled set it was trained on (the pre-training set for model 0, ``labelled_{i-1}`` after): its
  images, clutter's share of the labelled pixels, each clutter material's share of those clutter pixels,
  and every material's share of the labelled pixels;
* on the test set (one deterministic pass of the run's own ``model_i``): clutter's IoU and, per clutter
  material, its recall (the share of that material's test pixels predicted as clutter) and what the
  network predicts there most often instead;
* where the soil lies: the districts (``World.regions``) of the labelled set's soil pixels and of the test
  set's, and soil's test recall per district (records measured before this field show no district table).

With ``--control MATERIAL ...`` it re-trains labelled sets instead with those materials' pixels ignored,
with ``--in-district`` only where they lie in those districts, and with no materials as labelled (the plain
variant the others pair with); results in ``benchmarks/retrain_spread.py``'s folder (variant
``ignore_<materials>`` or ``--variant``), each with the network's soil recall per district, which
``--controls`` tables.

Usage:
    python benchmarks/clutter_materials.py --run <run> --json docs/benchmarks/clutter_materials/default_run.json
    python benchmarks/clutter_materials.py --json docs/benchmarks/clutter_materials/default_run.json   # the table only
    python benchmarks/clutter_materials.py --json docs/benchmarks/clutter_materials/     # one line per run
    python benchmarks/clutter_materials.py --run <run> --control MEADOW CROP --iterations 1 --seeds 0 1 2 3 4
    python benchmarks/clutter_materials.py --run <run> --control --variant <run name> --iterations 0 1
    python benchmarks/clutter_materials.py --run <run> --control SOIL --in-district fields --variant <name> \
        --iterations 1
    python benchmarks/clutter_materials.py --controls
    python benchmarks/clutter_materials.py --run <coverage run> --corners \
        --json docs/benchmarks/coverage_corners/synthetic_soil.json
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

logger = logging.getLogger("clutter_materials")

CLUTTER_MATERIALS = ("WATER", "SOIL", "CLUTTER_OBJECT")


def material_worlds(params, run: Path) -> dict[str, object]:
    """The run's worlds by name (``world``, ``holdout`` and the pre-training worlds' names), each with the
    material id of every pixel as its ``labels`` (``(H, W)`` uint8, ``Material`` values)."""
    from unittest import mock

    from ippal.config.params import typed_section
    from ippal.pipeline.tile_dataset import dataset_base
    from ippal.world.config import DatasetConfig
    from ippal.world.sources import build_worlds
    from ippal.world.synthetic import generator
    from ippal.world.synthetic.materials import NUM_MATERIALS

    dataset = typed_section(params, "dataset", DatasetConfig)
    if dataset.world.synthetic is None:
        raise SystemExit(f"dataset '{dataset.name}' is not a synthetic world: it has no materials to measure")
    identity = np.arange(NUM_MATERIALS, dtype=np.uint8)
    with mock.patch.object(generator, "class_lut", lambda: identity):
        flight, holdout, pretrain = build_worlds(dataset, dataset_base(run))
    worlds = {"world": flight, **{w.name: w for w in pretrain}}
    if holdout is not None:
        worlds["holdout"] = holdout
    return worlds


def set_materials(image_set, worlds: dict[str, object], camera) -> np.ndarray:
    """(N, H, W) material ids under every pixel of ``image_set``, cropped at each image's recorded pose from
    the world its record names (``world`` for collected images); checked against the set's labels."""
    from ippal.labelling.oracle import world_labels
    from ippal.world.synthetic.materials import class_lut

    names = [r.get("world", "world") for r in image_set.records]
    out = np.zeros(image_set.labels.shape, np.uint8)
    for name in dict.fromkeys(names):
        rows = [i for i, n in enumerate(names) if n == name]
        out[rows] = world_labels(image_set.subset(rows), worlds[name], camera)
    labels = image_set.labels
    known = labels != int(image_set.meta["classes"].get("ignore_index", 255))
    if not np.array_equal(class_lut()[out][known], labels[known]):
        raise SystemExit("the materials' classes differ from the set's labels: not the worlds this run was made from")
    return out


def set_districts(image_set, worlds: dict[str, object], camera) -> np.ndarray:
    """(N, H, W) district index (into the world's ``region_names``) under every pixel of ``image_set``,
    cropped as :func:`set_materials` crops the materials (the world's ``regions`` map in place of its labels)."""
    from ippal.labelling.oracle import world_labels

    names = [r.get("world", "world") for r in image_set.records]
    out = np.zeros(image_set.labels.shape, np.uint8)
    for name in dict.fromkeys(names):
        rows = [i for i, n in enumerate(names) if n == name]
        world = worlds[name]
        out[rows] = world_labels(image_set.subset(rows), replace(world, labels=world.regions), camera)
    return out


def district_shares(districts: np.ndarray, region_names: tuple[str, ...]) -> dict[str, float]:
    """Each district's share of ``districts`` (the district indices of some pixels), districts with none left
    out; empty where there are no pixels."""
    if not districts.size:
        return {}
    counts = np.bincount(districts.ravel(), minlength=len(region_names)) / districts.size
    return {region_names[i]: float(c) for i, c in enumerate(counts) if c > 0}


def shares(materials: np.ndarray, ids: list[int]) -> dict[str, float]:
    """Each clutter material's share of ``materials`` (the material ids of clutter pixels); 0 where none."""
    return {
        m: float((materials == c).mean()) if materials.size else 0.0
        for m, c in zip(CLUTTER_MATERIALS, ids, strict=True)
    }


def predict_labels(checkpoint, images: np.ndarray) -> np.ndarray:
    """(N, H, W) uint8: the class ``checkpoint`` predicts for every pixel of ``images`` ((N, H, W, 3) uint8),
    one deterministic pass in batches of 32 (the study evaluator)."""
    import torch

    from ippal.learning.inference import InferenceConfig, predict

    torch.manual_seed(0)
    return np.concatenate(
        [
            predict(checkpoint.members, images[s : s + 32], InferenceConfig(method="deterministic"))
            .labels.numpy()
            .astype(np.uint8)
            for s in range(0, len(images), 32)
        ]
    )


def soil_recall_by_district(
    predicted: np.ndarray, materials: np.ndarray, districts: np.ndarray, region_names: tuple[str, ...]
) -> dict[str, float]:
    """For each district holding soil: the share of its soil pixels that ``predicted`` calls clutter (all
    three arrays ``(N, H, W)``: predicted classes, material ids and district indices of the same pixels)."""
    from ippal.world.synthetic.materials import CLUTTER, Material

    soil = materials == int(Material.SOIL)
    guess = predicted == CLUTTER
    return {region_names[d]: float(guess[soil & (districts == d)].mean()) for d in np.unique(districts[soil])}


def ignored(
    labels: np.ndarray,
    materials: np.ndarray,
    material_ids: list[int],
    ignore_index: int,
    districts: np.ndarray | None = None,
    district_ids: list[int] | None = None,
) -> np.ndarray:
    """A copy of ``labels`` (N, H, W) with the pixels of ``material_ids`` set to ``ignore_index``; with
    ``district_ids``, only those of them that lie in those districts (``districts``: each pixel's index)."""
    drop = np.isin(materials, material_ids)
    if district_ids is not None:
        drop &= np.isin(districts, district_ids)
    out = labels.copy()
    out[drop] = ignore_index
    return out


def measure(run: Path) -> list[dict]:
    """One row per model of ``run`` (see the module docstring)."""
    from omegaconf import OmegaConf

    from ippal.config.params import typed_section
    from ippal.core.imageset import ImageSet
    from ippal.learning.models import load_checkpoint
    from ippal.pipeline.common import network_spec, set_threads
    from ippal.pipeline.layout import Layout
    from ippal.uav.camera import Camera, CameraConfig
    from ippal.world.synthetic.materials import CLUTTER, Material

    set_threads()
    params = OmegaConf.load(run / "params.yaml")
    layout = Layout(run)
    camera = Camera(typed_section(params, "uav.camera", CameraConfig))
    worlds = material_worlds(params, run)
    test = ImageSet.load(layout.set("test"), require_labels=True)
    test_materials = set_materials(test, worlds, camera)
    test_districts = set_districts(test, worlds, camera)
    region_names = worlds["world"].region_names
    test_soil = test_materials == int(Material.SOIL)
    names = test.meta["classes"]["names"]
    ignore = int(test.meta["classes"].get("ignore_index", 255))
    clutter = [int(Material[m]) for m in CLUTTER_MATERIALS]
    rows = []
    for index in range(len(params.iterations) + 1):
        trained_on = layout.set("pretrain") if index == 0 else layout.labelled(index - 1)
        labelled = ImageSet.load(trained_on, require_labels=True)
        materials = set_materials(labelled, worlds, camera)
        districts = set_districts(labelled, worlds, camera)
        known = labelled.labels != ignore
        in_clutter = materials[known & (labelled.labels == CLUTTER)]
        checkpoint = load_checkpoint(layout.model(index) / "model.pt", network_spec(params), names)
        predicted = predict_labels(checkpoint, test.images)
        truth, guess = test.labels == CLUTTER, predicted == CLUTTER
        valid = test.labels != ignore
        row = {
            "model": index,
            "trained_on": trained_on.name,
            "images": len(labelled),
            "clutter_share": float((labelled.labels[known] == CLUTTER).mean()),
            "pixel_share": {m.name: float((materials[known] == int(m)).mean()) for m in Material},
            "clutter_pixels": int(in_clutter.size),
            "material_share": shares(in_clutter, clutter),
            "test_clutter_iou": float((truth & guess).sum() / max(int(((truth | guess) & valid).sum()), 1)),
            "test_recall": {},
            "test_instead": {},
            "soil_by_district": district_shares(districts[known & (materials == int(Material.SOIL))], region_names),
            "test_soil_recall_by_district": soil_recall_by_district(
                predicted, test_materials, test_districts, region_names
            ),
        }
        for name, material in zip(CLUTTER_MATERIALS, clutter, strict=True):
            under = test_materials == material
            row["test_recall"][name] = float(guess[under].mean())
            counts = np.bincount(predicted[under].ravel(), minlength=len(names))
            counts[CLUTTER] = 0
            row["test_instead"][name] = names[int(counts.argmax())]
        rows.append(row)
        logger.info(f"model {index}: clutter IoU {row['test_clutter_iou']:.3f}")
    test_clutter = test_materials[test.labels == CLUTTER]
    rows.append(
        {
            "model": None,
            "trained_on": "test",
            "images": len(test),
            "clutter_share": float((test.labels[test.labels != ignore] == CLUTTER).mean()),
            "clutter_pixels": int(test_clutter.size),
            "material_share": shares(test_clutter, clutter),
            "soil_by_district": district_shares(test_districts[test_soil], region_names),
        }
    )
    return rows


def corners(run: Path) -> dict[str, object]:
    """The districts of the soil a coverage ``run`` from ``top_left`` would label from each start corner: the
    soil pixels under the union of the footprints of its last labelled set mirrored to that corner
    (``benchmarks/coverage_corners.py``, which does the same for the classes of any world), by district, and the
    pixels of each district seen."""
    from ippal.config.params import typed_section
    from ippal.core.imageset import ImageSet
    from ippal.pipeline.layout import Layout
    from ippal.uav.camera import Camera, CameraConfig
    from ippal.world.synthetic.materials import Material

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import coverage_corners

    params = coverage_corners.coverage_run(run)
    camera = Camera(typed_section(params, "uav.camera", CameraConfig))
    world = material_worlds(params, run)["world"]
    poses = np.array(ImageSet.load(Layout(run).labelled(len(params.iterations) - 1), require_labels=True).poses)
    soil = world.labels == int(Material.SOIL)
    names = world.region_names
    out: dict[str, object] = {"run": run.name, "images": len(poses), "world_m": list(world.size_m)}
    for corner in coverage_corners.MIRRORS:
        seen = coverage_corners.seen(coverage_corners.mirrored(poses, world.size_m, corner), camera, world)
        soil_regions = np.bincount(world.regions[seen & soil], minlength=len(names))
        seen_regions = np.bincount(world.regions[seen], minlength=len(names))
        out[corner] = {
            "soil_px_by_district": {names[i]: int(c) for i, c in enumerate(soil_regions) if c},
            "px_seen_by_district": {names[i]: int(c) for i, c in enumerate(seen_regions) if c},
        }
    return out


def control(
    run: Path,
    ignore: list[str],
    iterations: list[int],
    seeds: list[int],
    in_districts: list[str] | None = None,
    variant: str | None = None,
) -> None:
    """Re-train labelled sets of ``run`` with the pixels of the ``ignore`` materials set to the ignore index
    (with ``in_districts``, only those lying in these districts; with no materials, as labelled), everything
    else as ``benchmarks/retrain_spread.py`` does (the same seeds, so each result pairs with that script's
    plain variant of the run on the same set and seed); results in its folder, as ``variant`` (by default
    ``ignore_<materials>[_in_<districts>]``). Each record also holds the re-trained network's test recall of
    soil per district and of each clutter material (the table: ``--controls``)."""
    from omegaconf import OmegaConf

    from ippal.config.params import typed_section
    from ippal.core.imageset import ImageSet
    from ippal.pipeline.layout import Layout
    from ippal.uav.camera import Camera, CameraConfig
    from ippal.world.synthetic.materials import CLUTTER, Material

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import retrain_spread

    if not ignore and (variant is None or in_districts):
        raise SystemExit(
            "--control without materials re-trains the sets as labelled: it needs --variant, not --in-district"
        )
    unknown = [m for m in ignore if m not in Material.__members__]
    if unknown:
        raise SystemExit(f"--control {' '.join(unknown)}: not a material (one of {', '.join(Material.__members__)})")
    params = OmegaConf.load(run / "params.yaml")
    worlds = material_worlds(params, run)
    camera = Camera(typed_section(params, "uav.camera", CameraConfig))
    region_names = worlds["world"].region_names
    outside = [d for d in in_districts or [] if d not in region_names]
    if outside:
        raise SystemExit(
            f"--in-district {' '.join(outside)}: not a district of {run}'s world (one of {', '.join(region_names)})"
        )
    ids = [int(Material[m]) for m in ignore]
    district_ids = [region_names.index(d) for d in in_districts] if in_districts else None

    def without(labelled):
        labels = ignored(
            labelled.labels,
            set_materials(labelled, worlds, camera),
            ids,
            int(labelled.meta["classes"].get("ignore_index", 255)),
            set_districts(labelled, worlds, camera) if district_ids else None,
            district_ids,
        )
        return replace(labelled, labels=labels)

    test = ImageSet.load(Layout(run).set("test"), require_labels=True)
    test_materials = set_materials(test, worlds, camera)
    test_districts = set_districts(test, worlds, camera)

    def soil_recall(checkpoint) -> dict[str, object]:
        predicted = predict_labels(checkpoint, test.images)
        guess = predicted == CLUTTER
        return {
            "test_soil_recall_by_district": soil_recall_by_district(
                predicted, test_materials, test_districts, region_names
            ),
            "test_clutter_recall": {
                m: float(guess[test_materials == int(Material[m])].mean()) for m in CLUTTER_MATERIALS
            },
        }

    suffix = "_in_" + "_".join(in_districts) if in_districts else ""
    name = variant or "ignore_" + "_".join(m.lower() for m in ignore) + suffix
    what = f"pixels of {', '.join(ignore)}" + (f" in {', '.join(in_districts)}" if in_districts else "") + " ignored"
    relabel = (what, without) if ignore else None
    retrain_spread.measure(run, name, [], iterations, seeds, relabel=relabel, measure_more=soil_recall)


def controls_table(data: dict[str, dict[int, dict[int, dict]]]) -> str:
    """Markdown: for every re-training variant whose records hold the soil recall (``--control``; ``data`` as
    ``retrain_spread.load`` gives it), per iteration: the test mIoU, clutter IoU and soil recall per district
    (mean over seeds with its 95 % t half-width), and for a variant with other labels its paired difference
    (same labelled set, same seed) from the plain variant of the same sets."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import retrain_spread

    def cell(values: list[float], signed: bool = False) -> str:
        mean, half = retrain_spread.interval(values)
        sign = "+" if signed else ""
        return f"{mean:{sign}.3f}" + ("" if np.isnan(half) else f" ± {half:.3f}")

    lines = [
        "| variant | labels | iteration (images) | seeds | test mIoU | clutter IoU | soil recall per district "
        "| paired with | Δ mIoU | Δ clutter IoU | Δ soil recall per district |",
        "|---" * 11 + "|",
    ]
    for variant, by_iteration in data.items():
        records = [r for runs in by_iteration.values() for r in runs.values()]
        if not all("test_soil_recall_by_district" in r for r in records):
            continue
        reference = retrain_spread.reference_of(variant, data)
        plain = retrain_spread._by_set_and_seed(data[reference]) if reference else {}
        for iteration, runs in sorted(by_iteration.items()):
            rs = list(runs.values())
            districts = sorted({d for r in rs for d in r["test_soil_recall_by_district"]})
            recall = ", ".join(
                f"{d} {cell([r['test_soil_recall_by_district'].get(d, np.nan) for r in rs])}" for d in districts
            )
            pairs = [
                (r, plain[(r["labelled_md5"], r["seed"])]) for r in rs if (r.get("labelled_md5"), r["seed"]) in plain
            ]
            delta = ["", "", ""]
            if pairs and all("test_soil_recall_by_district" in p for _, p in pairs):
                delta = [
                    cell([r["deterministic"]["miou"] - p["deterministic"]["miou"] for r, p in pairs], True),
                    cell(
                        [
                            r["deterministic"]["per_class_iou"]["clutter"]
                            - p["deterministic"]["per_class_iou"]["clutter"]
                            for r, p in pairs
                        ],
                        True,
                    ),
                    ", ".join(
                        f"{d} "
                        + cell(
                            [
                                r["test_soil_recall_by_district"][d] - p["test_soil_recall_by_district"][d]
                                for r, p in pairs
                            ],
                            True,
                        )
                        for d in districts
                    ),
                ]
            lines.append(
                f"| {variant} | {rs[0].get('labels', 'as labelled')} | {iteration} ({rs[0]['labelled_images']}) | "
                f"{len(rs)} | {cell([r['deterministic']['miou'] for r in rs])} | "
                f"{cell([r['deterministic']['per_class_iou']['clutter'] for r in rs])} | {recall} | "
                f"{f'{reference} (n = {len(pairs)})' if pairs and delta[0] else ''} | {' | '.join(delta)} |"
            )
    return "\n".join(lines)


def table(rows: list[dict]) -> str:
    """Markdown: one line per model, then the test set's own composition."""
    head = (
        "| model | trained on (images) | clutter share | of it: water / soil / objects | "
        "soil / meadow + crop / track (% of pixels) | test clutter IoU | "
        "test recall: water / soil / objects | predicted instead: water / soil / objects |"
    )
    lines = [head, "|---" * 8 + "|"]
    for r in rows:
        shares = " / ".join(f"{r['material_share'][m]:.2f}" for m in CLUTTER_MATERIALS)
        if r["model"] is None:
            lines.append(f"| test set | ({r['images']}) | {r['clutter_share']:.3f} | {shares} | | | | |")
            continue
        recall = " / ".join(f"{r['test_recall'][m]:.2f}" for m in CLUTTER_MATERIALS)
        instead = " / ".join(r["test_instead"][m] for m in CLUTTER_MATERIALS)
        pixels = r["pixel_share"]
        vegetation = 100 * (pixels["MEADOW"] + pixels["CROP"])
        lines.append(
            f"| {r['model']} | {r['trained_on']} ({r['images']}) | {r['clutter_share']:.3f} | {shares} | "
            f"{100 * pixels['SOIL']:.2f} / {vegetation:.1f} / {100 * pixels['TRACK']:.1f} | "
            f"{r['test_clutter_iou']:.3f} | {recall} | {instead} |"
        )
    models = [r for r in rows if r["model"] is not None]
    iou = np.array([r["test_clutter_iou"] for r in models])
    rs = ", ".join(
        f"{m.lower()} {np.corrcoef(iou, [r['test_recall'][m] for r in models])[0, 1]:+.2f}" for m in CLUTTER_MATERIALS
    )
    lines += [
        "",
        f"Pearson r of test clutter IoU with each material's test recall over the {len(models)} models: {rs}.",
    ]
    if "soil_by_district" in rows[0]:
        lines += ["", district_table(rows)]
    return "\n".join(lines)


def _by_share(values: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.2f}" for k, v in sorted(values.items(), key=lambda kv: -kv[1])) or "none"


def district_table(rows: list[dict]) -> str:
    """Markdown: per model, the districts its labelled soil pixels lie in (shares) and its test recall of soil
    per district; last, the districts of the test set's soil pixels."""
    lines = [
        "| model | trained on (images) | soil (% of pixels) | its districts (share of its soil) "
        "| test soil recall per district |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        if r["model"] is None:
            lines.append(f"| test set | ({r['images']}) | | {_by_share(r['soil_by_district'])} | |")
            continue
        recall = ", ".join(f"{k} {v:.2f}" for k, v in sorted(r["test_soil_recall_by_district"].items()))
        lines.append(
            f"| {r['model']} | {r['trained_on']} ({r['images']}) | {100 * r['pixel_share']['SOIL']:.2f} | "
            f"{_by_share(r['soil_by_district'])} | {recall} |"
        )
    return "\n".join(lines)


def summary(runs: dict[str, list[dict]]) -> str:
    """Markdown: one line per run (name: its rows) with soil's test recall, its Pearson r with clutter's IoU,
    and what soil is predicted as where it is missed, over the run's re-trained models (1-10)."""
    lines = [
        "| run | test clutter IoU (min-max) | soil recall (min-max) | r(clutter IoU, soil recall) "
        "| soil predicted instead | the test soil's main district: recall (min-max); first model trained on "
        "its soil |",
        "|---|---|---|---|---|---|",
    ]
    for name, rows in runs.items():
        models = [r for r in rows if r["model"]]
        iou = [r["test_clutter_iou"] for r in models]
        soil = [r["test_recall"]["SOIL"] for r in models]
        instead = sorted({r["test_instead"]["SOIL"] for r in models})
        lines.append(
            f"| {name} | {min(iou):.2f}-{max(iou):.2f} | {min(soil):.2f}-{max(soil):.2f} | "
            f"{np.corrcoef(iou, soil)[0, 1]:+.2f} | {', '.join(instead)} | {_main_district(rows)} |"
        )
    return "\n".join(lines)


def _main_district(rows: list[dict], least: float = 0.1) -> str:
    """The district holding most of the test set's soil: its test recall over the re-trained models and the first
    model whose labelled soil lies at least ``least`` in it ("never"); "not measured" for rows without districts."""
    test = rows[-1].get("soil_by_district")
    if not test:
        return "not measured"
    district = max(test, key=test.get)
    models = [r for r in rows if r["model"]]
    recall = [r["test_soil_recall_by_district"].get(district, float("nan")) for r in models]
    first = next((r["model"] for r in models if r["soil_by_district"].get(district, 0.0) >= least), None)
    return f"{district} ({100 * test[district]:.0f} %): {min(recall):.2f}-{max(recall):.2f}; " + (
        f"model {first}" if first is not None else "never"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", type=Path, help="the working copy of a finished synthetic run (params.yaml, data/)")
    parser.add_argument(
        "--json", type=Path, help="results file: written with --run, read without (a folder: one line per file)"
    )
    parser.add_argument(
        "--control",
        nargs="*",
        metavar="MATERIAL",
        help="instead: re-train --iterations of --run with these materials' pixels ignored (MEADOW CROP; "
        "none: as labelled, for the plain --variant the controls pair with)",
    )
    parser.add_argument(
        "--in-district", nargs="+", metavar="DISTRICT", help="with --control: only the pixels in these districts"
    )
    parser.add_argument("--variant", help="with --control: the results' folder name (default ignore_<materials>)")
    parser.add_argument(
        "--controls", action="store_true", help="instead: the table of every --control variant measured"
    )
    parser.add_argument(
        "--corners",
        action="store_true",
        help="instead: the districts of the soil a coverage --run from top_left would label from each corner",
    )
    parser.add_argument("--iterations", type=int, nargs="+", default=[1])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stderr)
    if args.corners:
        if args.run is None or args.json is None:
            parser.error("--corners reads --run and writes --json")
        from ippal.core.atomic import atomic_write_text

        atomic_write_text(args.json, json.dumps(corners(args.run.resolve()), indent=2) + "\n")
        return
    if args.controls:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import retrain_spread

        sys.stdout.write(controls_table(retrain_spread.load()) + "\n")
        return
    if args.control is not None:
        if args.run is None:
            parser.error("--control re-trains the sets of --run")
        control(args.run.resolve(), args.control, args.iterations, args.seeds, args.in_district, args.variant)
        return
    if args.json is None:
        parser.error("--json is required (the results file)")
    if args.run is not None:
        from ippal.core.atomic import atomic_write_text

        atomic_write_text(args.json, json.dumps(measure(args.run.resolve()), indent=2) + "\n")
    elif args.json.is_dir():
        runs = {f.stem: json.loads(f.read_text()) for f in sorted(args.json.glob("*.json"))}
        sys.stdout.write(summary(runs) + "\n")
        return
    elif not args.json.is_file():
        raise SystemExit(f"{args.json}: not found (measure it first with --run)")
    sys.stdout.write(table(json.loads(args.json.read_text())) + "\n")


if __name__ == "__main__":
    main()
