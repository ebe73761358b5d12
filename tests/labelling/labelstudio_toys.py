"""Toys shared by the Label Studio tests: a one-mission project on disk, and what Label Studio exports."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from ippal.core.imageset import ImageSet
from ippal.labelling import labelstudio
from ippal.labelling.oracle import oracle_labels
from ippal.pipeline.layout import Layout
from ippal.uav.camera import Camera, CameraConfig
from ippal.world.classes import ClassSet
from ippal.world.world import World


def brush_result(labels: np.ndarray, classes: ClassSet) -> list[dict]:
    """Label Studio results painting ``labels`` ``(H, W)``: one brush region per class present."""
    return [
        labelstudio.brush_region(f"r{k}", labelstudio.LABEL, name, labels == k)
        for k, name in enumerate(classes.names)
        if (labels == k).any()
    ]


def annotate(tasks: list[dict], labels: np.ndarray, classes: ClassSet, start_id: int = 1) -> list[dict]:
    """Label Studio's JSON export of ``tasks`` after a person painted ``labels`` ``(N, H, W)``."""
    out = []
    for t, task in enumerate(copy.deepcopy(tasks)):
        result = brush_result(labels[int(task["data"]["ippal_id"])], classes)
        task.pop("predictions", None)
        task["id"] = start_id + t
        task["annotations"] = [
            {"id": 100 + t, "result": result, "was_cancelled": False, "ground_truth": False, "updated_at": "2026-01-01"}
        ]
        out.append(task)
    return out


def make_mission(root: Path, classes: ClassSet) -> tuple[ImageSet, np.ndarray]:
    """A project with a world, mission 0's three collected images and the empty labelled set.

    Returns the collected set and the labels a person would paint ``(3, 32, 32)`` uint8: the ground
    truth, with a strip of image 2 left unpainted (the ignore index).
    """
    rng = np.random.default_rng(0)
    labels = np.repeat(np.repeat(rng.integers(0, classes.num_classes, (12, 12)), 10, axis=0), 10, axis=1)
    world = World(rng.integers(0, 255, (120, 120, 3)).astype(np.uint8), labels.astype(np.uint8), 0.5, classes)
    layout = Layout(root)
    world.save(layout.world)
    camera = Camera(CameraConfig(altitude_m=8.0, resolution_px=(32, 32)))
    images, _, used = camera.capture_many(world, np.array([[10.0, 10.0, 8.0], [30.0, 25.0, 8.0], [50.0, 50.0, 8.0]]))
    collected = ImageSet(images, None, [{"pose": p.tolist()} for p in used])
    collected.save(layout.mission(0) / "collected")
    ImageSet.empty(collected.image_size).save(layout.labelled(-1))
    truth = oracle_labels(collected, world, camera).labels
    truth[2, :, :8] = classes.ignore_index
    return collected, truth
