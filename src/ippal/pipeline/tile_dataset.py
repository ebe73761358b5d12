"""Step ``tile_dataset``: build the flight world and cut the pre-training, validation and test sets.

Outputs (see :class:`~ippal.pipeline.layout.Layout`):

* ``data/world/``: the flight world (``image.png``, ``labels.png``, ``regions.png``, ``meta.json``).
* ``data/sets/{pretrain,pretrain_val,val,test}/``: image sets at the camera resolution, and
  ``data/sets/manifest.json`` recording what was made from which terrain.
* ``data/labelled/initial/``: the empty labelled set the first mission starts from.
* ``data/pictures/tile_dataset/``: the worlds with legends and contact sheets of the sets.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

from omegaconf import DictConfig

from ippal.config.params import typed_section
from ippal.config.root import find_project_root
from ippal.core.atomic import atomic_output_dir
from ippal.core.errors import IppalError
from ippal.core.imageset import ImageSet
from ippal.core.jsonio import write_json
from ippal.core.seeding import rng_for
from ippal.pipeline.layout import Layout
from ippal.report.pictures import image_grid, world_picture, write_png
from ippal.uav.camera import Camera, CameraConfig
from ippal.uav.survey import Region, checkerboard, split_region, survey, whole
from ippal.world.config import DatasetConfig
from ippal.world.sources import build_worlds
from ippal.world.world import World

logger = logging.getLogger(__name__)

SET_NAMES = ("pretrain", "pretrain_val", "val", "test")


def pretrain_regions(worlds: list[World], val_fraction: float) -> tuple[list[Region], list[Region]]:
    """Training and validation regions of the pre-training terrain, never overlapping.

    Many separate images: every k-th image (k ~ 1 / fraction) is reserved for validation. Few large
    worlds: each is cut into a training part and a validation part.
    """
    if len(worlds) >= 5:
        k = max(2, round(1.0 / val_fraction))
        val = [whole(w) for i, w in enumerate(worlds) if i % k == k - 1]
        train = [whole(w) for i, w in enumerate(worlds) if i % k != k - 1]
        return train, val
    train, val = [], []
    for w in worlds:
        v, t = split_region(w, val_fraction)
        train.append(t)
        val.append(v)
    return train, val


def dataset_base(stage_root: Path) -> Path:
    """The folder a relative ``dataset.root`` is read from: the project root, for the DVC stages (whose
    folder it is) and for sweep jobs alike, whose stage folders lie under the sweeps root
    (``sweeps/shared/tile_dataset-<key>``): ``$IPPAL_ROOT``, else the nearest folder holding
    ``conf/config.yaml`` above ``stage_root``, else above the working directory; ``stage_root`` itself
    where there is none."""
    for start in (stage_root, Path.cwd()):
        try:
            return find_project_root(start)
        except IppalError:
            continue
    return stage_root


def run(params: DictConfig, root: Path) -> dict:
    """Build worlds and sets from ``params.dataset`` and ``params.uav.camera``; returns the manifest."""
    dataset = typed_section(params, "dataset", DatasetConfig)
    camera = Camera(typed_section(params, "uav.camera", CameraConfig))
    layout = Layout(root)

    flight, holdout, pretrain_worlds = build_worlds(dataset, dataset_base(root))
    camera.check_fits(flight)
    if holdout is not None:
        camera.check_fits(holdout)

    sets_cfg = dataset.sets
    if sets_cfg.test_source == "holdout":
        assert holdout is not None
        block = max(sets_cfg.split_block_m, 1.5 * max(camera.footprint_size_m()))
        val_regions, test_regions = checkerboard(
            holdout, block, sets_cfg.val_fraction, rng_for(dataset.seed, "sets", "split")
        )
    else:
        val_regions = test_regions = [whole(flight)]
    train_regions, pval_regions = pretrain_regions(pretrain_worlds, sets_cfg.pretrain_val_fraction)
    plan = {
        "pretrain": (train_regions, sets_cfg.pretrain),
        "pretrain_val": (pval_regions, sets_cfg.pretrain_val),
        "val": (val_regions, sets_cfg.val),
        "test": (test_regions, sets_cfg.test),
    }
    footprint_m = camera.footprint_size_m()
    manifest: dict = {
        "dataset": dataset.name,
        "seed": dataset.seed,
        "camera": {
            "altitude_m": camera.config.altitude_m,
            "fov_deg": list(camera.config.fov_deg),
            "resolution_px": list(camera.resolution),
            "footprint_m": list(footprint_m),
        },
        "flight_world": flight.metadata(),
        "holdout_world": None if holdout is None else holdout.metadata(),
        "pretrain_worlds": [w.name for w in pretrain_worlds],
        "sets": {},
    }
    built: dict[str, ImageSet] = {}
    for name, (regions, count) in plan.items():
        image_set = survey(regions, camera, count, rng_for(dataset.seed, "sets", name), name)
        classes = regions[0].world.classes
        image_set.meta = {
            "name": name,
            "classes": classes.to_dict(),
            "gsd_m": regions[0].world.gsd_m,
            "footprint_m": list(footprint_m),
            "regions": [{"world": r.world.name, "bounds_m": list(r.bounds_m)} for r in regions[:16]],
        }
        built[name] = image_set
        fractions = _label_fractions(image_set, classes.num_classes, classes.ignore_index)
        manifest["sets"][name] = {
            "count": len(image_set),
            "image_size_px": list(image_set.image_size[::-1]),
            "classes": list(classes.names),
            "class_fractions": dict(zip([*classes.names, "ignore"], fractions, strict=True)),
            "worlds": sorted({r["world"] for r in image_set.records}),
        }

    flight.save(layout.world)
    with atomic_output_dir(layout.sets) as tmp:
        for name, image_set in built.items():
            image_set.write_into(tmp / name)
        write_json(tmp / "manifest.json", manifest)
    ImageSet.empty(
        camera.resolution[::-1], labelled=True, meta={"name": "initial", "classes": flight.classes.to_dict()}
    ).save(layout.labelled(-1))
    with atomic_output_dir(layout.pictures / "tile_dataset") as tmp:
        write_png(tmp / "world.png", world_picture(flight))
        if holdout is not None:
            write_png(tmp / "holdout.png", world_picture(holdout))
        write_png(tmp / "pretrain.png", world_picture(max(pretrain_worlds, key=lambda w: w.image.size)))
        for name, image_set in built.items():
            n = min(len(image_set), 32)
            classes = plan[name][0][0].world.classes
            assert image_set.labels is not None
            write_png(
                tmp / f"set_{name}.png", image_grid(image_set.images[:n], image_set.labels[:n], classes.colourise)
            )
    logger.info(_summary(manifest))
    return manifest


def _label_fractions(image_set: ImageSet, num_classes: int, ignore_index: int) -> list[float]:
    import numpy as np

    assert image_set.labels is not None
    counts = np.bincount(image_set.labels.ravel(), minlength=256).astype(float)
    total = max(counts.sum(), 1.0)
    return [*(counts[:num_classes] / total).tolist(), float(counts[ignore_index] / total)]


def _summary(manifest: dict) -> str:
    w = manifest["flight_world"]
    fp = manifest["camera"]["footprint_m"]
    lines = [
        f"flight world '{w['name']}': {w['size_m'][0]:.0f} x {w['size_m'][1]:.0f} m at {w['gsd_m']:g} m/px "
        f"({math.floor(w['size_m'][0] / fp[0])} x {math.floor(w['size_m'][1] / fp[1])} footprints of "
        f"{fp[0]:.0f} x {fp[1]:.0f} m)"
    ]
    for name, info in manifest["sets"].items():
        lines.append(
            f"  {name:13s} {info['count']:5d} images from {', '.join(info['worlds'][:3])}"
            f"{' ...' if len(info['worlds']) > 3 else ''}"
        )
    return "\n".join(lines)
