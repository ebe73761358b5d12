"""The oracle labeller: ground-truth labels of the world at the imaged poses, for the requested pixels."""

from __future__ import annotations

import numpy as np

from ippal.core.imageset import ImageSet
from ippal.labelling.annotators import Request
from ippal.uav.camera import Camera
from ippal.world.world import World

POSE_PRECISION_M = 5e-5
"""How far a recorded pose may lie from the pose imaged: a mission records poses rounded to 4 decimals
(``pipeline/mission.py``), i.e. to within half of 0.1 mm."""


def world_labels(collected: ImageSet, world: World, camera: Camera) -> np.ndarray:
    """(N, H, W) uint8 ground truth of the collected images (same crop and resampling as each image).

    Each image is captured again at its recorded pose and must equal the collected one. A pose that lay
    within :data:`POSE_PRECISION_M` of a half-pixel boundary of the footprint can round, once recorded, to
    the neighbouring pixel: then the poses at the ends of that interval (x and y) are tried, and the one
    that gives back the collected image bit for bit supplies the labels.
    """
    h, w = collected.image_size
    labels = np.zeros((len(collected), h, w), np.uint8)
    for i, pose in enumerate(collected.poses):
        for candidate in _recorded_pose_candidates(pose):
            image, labels[i], _ = camera.capture(world, candidate)
            if np.array_equal(image, collected.images[i]):
                break
        else:
            raise ValueError(f"image {i} of the collected set does not match the world at its pose {pose.tolist()}")
    return labels


def _recorded_pose_candidates(pose: np.ndarray) -> list[np.ndarray]:
    """The recorded pose first, then the poses its rounding could have come from that differ in x or y."""
    offsets = (0.0, -POSE_PRECISION_M, POSE_PRECISION_M)
    return [pose + np.array([dx, dy, 0.0]) for dx in offsets for dy in offsets]


def answer(labels: np.ndarray, request: Request, ignore_index: int) -> np.ndarray:
    """What a labeller who knows ``labels`` (H, W) answers to ``request``; ``ignore_index`` elsewhere.

    Point requests get the label of each requested pixel. Region requests get one class per region,
    the most frequent non-ignore label in it (ties: the lower class index; ignore if it has none),
    written to every pixel of the region, as a person who labels a superpixel with one click would.
    """
    out = np.full(labels.shape, ignore_index, np.uint8)
    if request.regions is None:
        out[request.mask] = labels[request.mask]
        return out
    regions = request.regions[request.mask]
    values = labels[request.mask].astype(np.int64)
    count = int(regions.max()) + 1 if regions.size else 0
    votes = np.zeros((count, 256), np.int64)
    keep = values != ignore_index
    np.add.at(votes, (regions[keep], values[keep]), 1)
    majority = np.where(votes.any(axis=1), votes.argmax(axis=1), ignore_index).astype(np.uint8)
    out[request.mask] = majority[regions]
    return out


def oracle_labels(collected: ImageSet, world: World, camera: Camera) -> ImageSet:
    """The collected images with their dense ground-truth labels."""
    return ImageSet(
        collected.images,
        world_labels(collected, world, camera),
        [{**r, "labelled_by": "oracle"} for r in collected.records],
        dict(collected.meta),
    )
