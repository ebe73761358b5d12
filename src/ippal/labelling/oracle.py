"""The oracle labeller: ground-truth labels of the world at the imaged poses."""

from __future__ import annotations

import numpy as np

from ippal.core.imageset import ImageSet
from ippal.uav.camera import Camera
from ippal.world.world import World


def oracle_labels(collected: ImageSet, world: World, camera: Camera) -> ImageSet:
    """The collected images with their ground-truth labels (same crop and resampling as the image)."""
    h, w = collected.image_size
    labels = np.zeros((len(collected), h, w), np.uint8)
    for i, pose in enumerate(collected.poses):
        image, labels[i], _ = camera.capture(world, pose)
        if not np.array_equal(image, collected.images[i]):
            raise ValueError(f"image {i} of the collected set does not match the world at its pose {pose.tolist()}")
    return ImageSet(
        collected.images, labels, [{**r, "labelled_by": "oracle"} for r in collected.records], dict(collected.meta)
    )
