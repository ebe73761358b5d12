"""Step ``mission@i``: fly mission i with model i, collecting training images under the budget.

Inputs: the world, model i, the labelled set before mission i (for the informed map prior with its
training counts, and the novelty database), the first ``evaluation.signal_images`` test images (for the
signal). With ``mapping.informed_prior: false`` every mission starts from an empty map: no semantics, no
acquisition scores and no training counts (the paper's ablation). Outputs ``data/missions/mission_ii/``:

* ``collected/``: the images taken (unlabelled image set; poses in the manifest),
* ``predictions/``: what the network predicted of each collected image in flight (classes, entropy,
  acquisition score; :mod:`ippal.mission.predictions`), from which sparse annotators choose pixels,
* ``maps/``: the terrain map layers at the end of the mission,
* ``path.json`` and ``metrics.json``: the flight log and its summary; ``metrics.json``'s ``signal`` says
  how well the acquisition score ranks the pixels the model misclassifies (AUROC), with the error rate,
  the ECE and the pixels (:mod:`ippal.acquisition.signal`), on the ``collected`` images (as predicted in
  flight, against the world's labels) and on the ``test`` subset (null if ``evaluation.signal_images``
  is 0); MLflow gets them as ``signal/test_auroc``, ``signal/collected_ece``, ...;

and ``data/pictures/mission_ii/``: the path over the orthomosaic, the map layers (and the informed
prior), declared as DVC plots.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from ippal.acquisition.base import Acquisition
from ippal.acquisition.signal import UncertaintySignal
from ippal.config.params import section, typed_section
from ippal.config.targets import instantiate
from ippal.core.atomic import atomic_output_dir
from ippal.core.imageset import ImageSet
from ippal.core.jsonio import write_json
from ippal.core.seeding import derive_seed, rng_for
from ippal.learning.inference import InferenceConfig
from ippal.learning.models import Checkpoint, load_checkpoint
from ippal.mapping.grid import Grid, MappingConfig
from ippal.mapping.prior import UnobservedPrior
from ippal.mapping.terrain import Observation, TerrainMap
from ippal.mission.config import MissionConfig
from ippal.mission.perception import Perception
from ippal.mission.predictions import MissionPredictions
from ippal.mission.runner import FlightLog, fly
from ippal.pipeline.common import inference_config, network_spec, set_threads
from ippal.pipeline.evaluation_config import EvaluationConfig
from ippal.pipeline.layout import Layout
from ippal.planning.base import MissionContext, Planner
from ippal.report.maps import map_picture, path_picture
from ippal.report.pictures import write_png
from ippal.tracking.runs import tracked_step
from ippal.uav.camera import Camera, CameraConfig
from ippal.uav.flight import DynamicsConfig
from ippal.world.world import World

logger = logging.getLogger(__name__)

BATCH = 32


def build_acquisition(params: DictConfig) -> Acquisition:
    return instantiate(section(params, "acquisition"), "acquisition", "acquisition", Acquisition)


def build_planner(params: DictConfig) -> Planner:
    return instantiate(section(params, "planner"), "planner", "planner", Planner)


def fuse_images(
    perception: Perception,
    tmap: TerrainMap,
    image_set: ImageSet,
    grid: Grid,
    footprint_m: tuple[float, float],
    layer: str,
    training: bool,
) -> None:
    """Predict and fuse every image of a set at its recorded pose (the informed map prior)."""
    poses = image_set.poses
    for start in range(0, len(image_set), BATCH):
        percepts = perception.observe(image_set.images[start : start + BATCH])
        for pose, percept in zip(poses[start : start + BATCH], percepts, strict=True):
            tmap.fuse(
                Observation(
                    grid.footprint(pose[0], pose[1], footprint_m), percept.probs, {layer: percept.scores}, training
                )
            )


def initial_map(
    perception: Perception,
    earlier: ImageSet,
    grid: Grid,
    footprint_m: tuple[float, float],
    layer: str,
    mapping_cfg: MappingConfig,
    num_classes: int,
) -> TerrainMap:
    """The terrain map a mission starts from.

    ``mapping.informed_prior: true``: every earlier labelled image re-fused with the current model, each
    counted in the training-count map T. false: an empty map (semantic and acquisition layers, hit
    counts and T all empty), whatever was collected before.
    """
    tmap = TerrainMap(grid, num_classes, (layer,), mapping_cfg.logodds_dtype)
    if mapping_cfg.informed_prior and len(earlier):
        fuse_images(perception, tmap, earlier, grid, footprint_m, layer, training=True)
    return tmap


def build_feature_database(
    perception: Perception, acquisition: Acquisition, earlier: ImageSet, pretrain: ImageSet | None, seed: int
) -> int:
    """(Re)build ``acquisition``'s feature database with the current model; returns the images used.

    The database holds the features of every earlier labelled image and of the first
    ``acquisition.database_pretrain_images`` images of ``pretrain`` (None: no pre-training images).
    """
    acquisition.reset_database(seed)
    sources = [earlier]
    if pretrain is not None and acquisition.database_pretrain_images > 0:
        sources.append(pretrain.subset(np.arange(min(len(pretrain), acquisition.database_pretrain_images))))
    used = 0
    for image_set in sources:
        for start in range(0, len(image_set), BATCH):
            acquisition.add_training_features(perception.features(image_set.images[start : start + BATCH]))
        used += len(image_set)
    return used


def run(params: DictConfig, root: Path, iteration: int) -> dict:
    set_threads()
    layout = Layout(root)
    seed = int(section(params, "seed"))
    spec = network_spec(params)
    inference = inference_config(params)
    acquisition = build_acquisition(params)
    acquisition.check_inference(inference, spec.ensemble_size)  # a mismatch stops before any loading
    world = World.load(layout.world)
    camera = Camera(typed_section(params, "uav.camera", CameraConfig))
    camera.check_fits(world)
    dynamics = typed_section(params, "uav.dynamics", DynamicsConfig)
    mission_cfg = typed_section(params, "mission", MissionConfig)
    mapping_cfg = typed_section(params, "mapping", MappingConfig)
    checkpoint = load_checkpoint(layout.model(iteration) / "model.pt", spec, world.classes.names)
    planner = build_planner(params)
    earlier = ImageSet.load(layout.labelled(iteration - 1))
    perception = Perception(checkpoint, inference, acquisition, derive_seed(seed, "mission", iteration))
    layer = acquisition.layer
    unobserved = UnobservedPrior(acquisition.prior_for(world.classes.num_classes), acquisition.prior_quantile)
    footprint = camera.footprint_size_m()
    grid = Grid.for_world(world.size_m, mapping_cfg.cell_m)

    database_images = 0
    if acquisition.uses_feature_database:
        pretrain = ImageSet.load(layout.set("pretrain")) if acquisition.database_pretrain_images > 0 else None
        database_images = build_feature_database(
            perception, acquisition, earlier, pretrain, derive_seed(seed, "novelty", iteration)
        )
    # Per-mission state (the random control's generator and running mean) starts before the first score.
    acquisition.start_mission(derive_seed(seed, "acquisition", iteration))
    tmap = initial_map(perception, earlier, grid, footprint, layer, mapping_cfg, world.classes.num_classes)
    prior_map = None
    if mapping_cfg.informed_prior and len(earlier):
        prior_map = map_picture(
            tmap,
            world.classes,
            f"informed prior before mission {iteration}: "
            f"{len(earlier)} earlier images, re-fused with model {iteration}",
        )

    context = MissionContext(
        camera.pose_bounds(world.size_m),
        camera.config.altitude_m,
        footprint,
        dynamics,
        grid,
        mission_cfg.budget_s,
        iteration,
        rng_for(seed, "mission", iteration, "planner"),
    )
    with tracked_step(
        params,
        root,
        f"mission@{iteration}",
        {
            "planner": section(params, "planner"),
            "acquisition": section(params, "acquisition"),
            "mission": section(params, "mission"),
        },
    ) as (_, run_handle):
        log = fly(
            world,
            camera,
            context,
            planner,
            perception,
            tmap,
            mission_cfg,
            layer,
            unobserved,
            mapping_cfg.sensor_rate_hz,
            label=f"mission {iteration}",
            signal=(collected_signal := _new_signal(params, world)),  # the collected images, as predicted in flight
        )
        metrics = _metrics(log, mission_cfg, len(earlier), database_images, tmap, layer)
        metrics["signal"] = {
            "collected": collected_signal.compute(),
            "test": _test_signal(params, layout, world, checkpoint, inference, acquisition, seed, iteration),
        }
        with atomic_output_dir(layout.mission(iteration)) as tmp:
            records = [
                {
                    "pose": [round(float(v), 4) for v in p],
                    "mission": iteration,
                    "index": k,
                    "budget_left_s": round(b, 3),
                }
                for k, (p, b) in enumerate(zip(log.poses, log.budget_left_s, strict=True))
            ]
            ImageSet(
                np.stack(log.images),
                None,
                records,
                {"name": f"collected_{iteration:02d}", "classes": world.classes.to_dict()},
            ).write_into(tmp / "collected")
            MissionPredictions(
                np.stack(log.predicted), np.stack(log.entropy), np.stack(log.scores), world.classes.num_classes, layer
            ).write_into(tmp / "predictions")
            tmap.write_into(tmp / "maps", mapping_cfg.store_dtype)
            write_json(
                tmp / "path.json",
                {"poses": [r["pose"] for r in records], "leg_costs_s": log.leg_costs_s, "stop_reason": log.stop_reason},
            )
            write_json(tmp / "metrics.json", metrics)
        with atomic_output_dir(layout.mission_pictures(iteration)) as pictures:
            write_png(
                pictures / "path.png",
                path_picture(
                    world, np.asarray(log.poses), footprint, earlier.poses, f"mission {iteration} ({planner.name})"
                ),
            )
            write_png(pictures / "maps.png", map_picture(tmap, world.classes, f"maps after mission {iteration}"))
            if prior_map is not None:
                write_png(pictures / "prior.png", prior_map)
        timing = _timing(log)
        if run_handle is not None:
            run_handle.log_metrics(
                {
                    **{k: v for k, v in metrics.items() if isinstance(v, (int, float))},
                    **_flat_signal(metrics),
                    **timing,
                },
                step=iteration,
            )
            run_handle.log_artifacts(layout.mission_pictures(iteration), "pictures")
    logger.info(
        f"mission {iteration}: {metrics['images']} images, {metrics['flight_time_s']:.0f} of "
        f"{mission_cfg.budget_s:.0f} s, path {metrics['path_length_m']:.0f} m, planning median "
        f"{timing['plan_ms_median']:.2f} ms, max {timing['plan_ms_max']:.2f} ms; {log.stop_reason}; "
        f"{layer} AUROC for misclassified pixels: collected {metrics['signal']['collected']['auroc']:.3f}, "
        f"test {(metrics['signal']['test'] or {}).get('auroc', math.nan):.3f}"
    )
    return metrics


def _new_signal(params: DictConfig, world: World) -> UncertaintySignal:
    bins = typed_section(params, "evaluation", EvaluationConfig, required=False).ece_bins
    return UncertaintySignal(world.classes.num_classes, world.classes.ignore_index, bins)


def _test_signal(
    params: DictConfig,
    layout: Layout,
    world: World,
    checkpoint: Checkpoint,
    inference: InferenceConfig,
    acquisition: Acquisition,
    seed: int,
    iteration: int,
) -> dict | None:
    """The signal of the acquisition score on the first ``evaluation.signal_images`` test images (None if 0).

    Predicted with the mission's model and inference (MC masks from ``derive_seed(seed, "signal",
    iteration)``) and scored by the mission's acquisition function as it stands after the flight (novelty
    against its database of the labelled, pre-training and collected images).
    """
    n = typed_section(params, "evaluation", EvaluationConfig, required=False).signal_images
    if n == 0:
        return None
    test = ImageSet.load(layout.set("test"), require_labels=True)
    test = test.subset(np.arange(min(n, len(test))))
    assert test.labels is not None
    perception = Perception(checkpoint, inference, acquisition, derive_seed(seed, "signal", iteration))
    signal = _new_signal(params, world)
    for start in range(0, len(test), BATCH):
        percepts = perception.observe(test.images[start : start + BATCH])
        signal.update(
            np.stack([p.probs for p in percepts]),
            np.stack([p.scores for p in percepts]),
            test.labels[start : start + BATCH],
        )
    return signal.compute()


def _flat_signal(metrics: dict) -> dict[str, float]:
    """``signal/test_auroc``, ``signal/collected_ece``, ... for MLflow."""
    return {
        f"signal/{part}_{key}": float(value)
        for part, values in metrics["signal"].items()
        if values is not None
        for key, value in values.items()
    }


def _timing(log: FlightLog) -> dict[str, float]:
    """Planning times (kept out of the DVC outputs, which must not change between identical runs)."""
    plan = np.asarray(log.plan_ms) if log.plan_ms else np.zeros(1)
    return {"plan_ms_median": float(np.median(plan)), "plan_ms_max": float(plan.max())}


def _metrics(
    log: FlightLog, cfg: MissionConfig, earlier: int, database_images: int, tmap: TerrainMap, layer: str
) -> dict:
    observed = tmap.hits > 0
    priors = np.asarray(log.priors, np.float64)
    return {
        "images": len(log.poses),
        "path_length_m": round(log.path_length_m, 3),
        "flight_time_s": round(float(sum(log.leg_costs_s)), 3),
        "budget_s": cfg.budget_s,
        "stream_images": log.stream_images,
        "earlier_images": earlier,
        "novelty_database_images": database_images,
        "mapped_fraction": float(observed.mean()),
        f"mean_{layer}_observed": float(tmap.means[layer][observed].mean()) if observed.any() else math.nan,
        # The unobserved-cell score the planner assumed (acquisition.prior_quantile: it follows the map).
        "unobserved_prior_median": float(np.median(priors)) if priors.size else math.nan,
        "unobserved_prior_min": float(priors.min()) if priors.size else math.nan,
        "unobserved_prior_max": float(priors.max()) if priors.size else math.nan,
        "stop_reason": log.stop_reason,
    }
