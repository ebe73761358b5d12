"""Step ``label@i``: label the images of mission i and append them to the labelled set.

The annotator (``annotator`` config group) chooses the pixels of each collected image to label, from
the mission's in-flight predictions where it needs them; the oracle (the world's ground truth) or a
person (``labelling.mode: human``) answers them, every other pixel is the ignore index. With
``labelling.pseudo_labels.enabled`` the mission's terrain map adds pseudo labels where no human label
is (:mod:`ippal.labelling.pseudo`), stored apart from the human labels.

Output ``data/labelled/labelled_ii/``: every image labelled so far (missions 0..i), cumulative, so that
re-training i reads one folder. Each image's record holds its cost, ``human_pixels`` and ``clicks``
(None for dense labels), and ``pseudo_pixels`` / ``pseudo_correct`` (pseudo labels that equal the
world's ground truth: measured, never used); ``meta["cost"]`` sums them over the set (None where an
earlier image has no record of it).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from ippal.config.iterations import mission_name
from ippal.config.params import section, typed_section
from ippal.config.targets import instantiate
from ippal.core.errors import DataError
from ippal.core.imageset import ImageSet
from ippal.core.seeding import rng_for
from ippal.labelling import human, labelstudio
from ippal.labelling.annotators import Annotator, Request
from ippal.labelling.config import LabellingConfig
from ippal.labelling.oracle import answer, world_labels
from ippal.labelling.pseudo import project_map, pseudo_labels, score_threshold
from ippal.mapping.terrain import TerrainMap
from ippal.mission.predictions import MissionPredictions
from ippal.pipeline.layout import Layout
from ippal.tracking.runs import tracked_step
from ippal.uav.camera import Camera, CameraConfig
from ippal.world.world import World

logger = logging.getLogger(__name__)

COST_KEYS = ("human_pixels", "clicks", "pseudo_pixels", "pseudo_correct")


def build_annotator(params: DictConfig) -> Annotator:
    node = section(params, "annotator")
    annotator = instantiate(node, "annotator", "annotator", Annotator)
    annotator.name = str(node.get("name", type(annotator).__name__))
    return annotator


def requests_for(
    annotator: Annotator, collected: ImageSet, predictions: MissionPredictions | None, seed: int, iteration: int
) -> list[Request]:
    """One request per collected image, each from its own generator (adding an image shifts no other).
    ``predictions`` (when given) holds one entry per collected image; :func:`run` checks it."""
    return [
        annotator.request(
            collected.images[k],
            None if predictions is None else predictions[k],
            rng_for(seed, "label", iteration, "annotator", k),
        )
        for k in range(len(collected))
    ]


def set_cost(records: list[dict]) -> dict:
    """The cost of a labelled set from its records: images, and each of :data:`COST_KEYS` summed
    (None when an image has no value for it)."""
    cost: dict = {"images": len(records)}
    for key in COST_KEYS:
        values = [r.get(key) for r in records]
        cost[key] = None if any(v is None for v in values) else int(sum(values))
    return cost


def run(params: DictConfig, root: Path, iteration: int) -> dict:
    layout = Layout(root)
    cfg = typed_section(params, "labelling", LabellingConfig, required=False)
    annotator = build_annotator(params)
    seed = int(section(params, "seed"))
    mission_dir = layout.mission(iteration)
    collected = ImageSet.load(mission_dir / "collected")
    earlier = ImageSet.load(layout.labelled(iteration - 1), require_labels=True)
    world = World.load(layout.world)
    ignore = world.classes.ignore_index
    camera = Camera(typed_section(params, "uav.camera", CameraConfig))
    truth = world_labels(collected, world, camera)
    predictions = None
    if annotator.needs_predictions:
        predictions = MissionPredictions.load(mission_dir / "predictions")
        if len(predictions) != len(collected):
            raise DataError(
                mission_dir / "predictions",
                f"{len(predictions)} kept predictions for {len(collected)} collected images in "
                f"{mission_dir / 'collected'} (expected one per image: re-run mission@{iteration})",
            )
    requests = requests_for(annotator, collected, predictions, seed, iteration)
    requested = np.stack([r.mask for r in requests]) if len(requests) else np.zeros((0, *collected.image_size), bool)
    if cfg.mode == "oracle":
        source, by, base_records = truth, "oracle", collected.records
    else:
        folder = (root / cfg.folder / mission_name(iteration)).resolve()
        asked = None if all(r.dense for r in requests) else requested
        if cfg.tool == "labelstudio":
            classes = _predicted_classes(mission_dir)
            labelstudio.export(collected, folder, world.classes, classes, asked)
            imported = labelstudio.import_labels(collected, folder, world.classes)
        else:
            human.export(collected, folder, world.classes, cfg.label_format, asked)
            imported = human.import_labels(collected, folder, world.classes, cfg.label_format)
        assert imported.labels is not None
        source, by, base_records = imported.labels, "human", imported.records  # records keep e.g. the task
    labels = np.stack([answer(source[k], r, ignore) for k, r in enumerate(requests)]) if requests else truth.copy()

    pseudo = None
    if cfg.pseudo_labels.enabled and len(collected):
        tmap = TerrainMap.load(mission_dir / "maps")
        layer = sorted(tmap.means)[0]
        view = project_map(tmap, layer, collected.poses, camera.footprint_size_m(), collected.image_size)
        threshold = score_threshold(tmap, layer, cfg.pseudo_labels.max_score_quantile)
        pseudo = pseudo_labels(
            view, requested, cfg.pseudo_labels, threshold, ignore, rng_for(seed, "label", iteration, "pseudo")
        )

    records = []
    for k, (record, request) in enumerate(zip(base_records, requests, strict=True)):
        cost = {"human_pixels": request.pixels, "clicks": request.clicks, "pseudo_pixels": 0, "pseudo_correct": 0}
        if pseudo is not None:
            has = pseudo[k] != ignore
            cost["pseudo_pixels"] = int(has.sum())
            cost["pseudo_correct"] = int((has & (pseudo[k] == truth[k])).sum())
        records.append({**record, "labelled_by": by, "annotator": annotator.name, **cost})
    new = ImageSet(collected.images, labels, records, dict(collected.meta), pseudo)
    cumulative = earlier.concatenate(new)
    cumulative.meta = {
        "name": f"labelled after mission {iteration}",
        "classes": world.classes.to_dict(),
        "missions": iteration + 1,
        "cost": set_cost(cumulative.records),
    }
    new_cost = set_cost(records)
    with tracked_step(params, root, f"label@{iteration}") as (_, run_handle):
        cumulative.save(layout.labelled(iteration))
        if run_handle is not None:
            run_handle.log_metrics(_mlflow_metrics(new_cost, cumulative.meta["cost"]), step=iteration)
    logger.info(
        f"label {iteration}: {len(new)} new images ({cfg.mode}, annotator {annotator.name}: "
        f"{new_cost['human_pixels']} human pixels, {new_cost['pseudo_pixels']} pseudo pixels"
        + (
            f" {new_cost['pseudo_correct'] / new_cost['pseudo_pixels']:.1%} correct"
            if new_cost["pseudo_pixels"]
            else ""
        )
        + f"), {len(cumulative)} labelled in all"
    )
    return {"new": len(new), "total": len(cumulative), "cost": cumulative.meta["cost"]}


def _predicted_classes(mission_dir: Path) -> np.ndarray | None:
    """The mission's predicted classes (N, H, W) uint8 for pre-annotations; None for a mission flown before
    predictions were kept."""
    folder = mission_dir / "predictions"
    return MissionPredictions.load(folder).classes if (folder / "meta.json").is_file() else None


def _mlflow_metrics(new: dict, total: dict) -> dict[str, float]:
    """``new_images``, ``labelled_images``, ``cost/new_human_pixels``, ``cost/human_pixels``, ... and
    ``cost/new_pseudo_accuracy`` / ``cost/pseudo_accuracy`` where pseudo labels exist."""
    out: dict[str, float] = {"new_images": new["images"], "labelled_images": total["images"]}
    for prefix, cost in (("cost/new_", new), ("cost/", total)):
        for key in COST_KEYS:
            if cost[key] is not None:
                out[f"{prefix}{key}"] = float(cost[key])
        if cost["pseudo_pixels"] and cost["pseudo_correct"] is not None:
            out[f"{prefix}pseudo_accuracy"] = cost["pseudo_correct"] / cost["pseudo_pixels"]
    return out
