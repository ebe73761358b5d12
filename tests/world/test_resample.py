"""Labels are only ever resampled nearest-neighbour: values stay in the class set after every resize."""

import numpy as np
import pytest

from ippal.uav.camera import Camera, CameraConfig
from ippal.world.classes import IGNORE_INDEX, POTSDAM_CLASSES, POTSDAM_COLOURS, ClassSet
from ippal.world.resample import resize_image, resize_labels, scale_world_arrays
from ippal.world.world import World


@pytest.mark.parametrize("size", [(7, 5), (64, 64), (333, 129), (1, 1), (200, 401)])
def test_resized_labels_keep_only_input_values(size):
    rng = np.random.default_rng(0)
    classes = np.array([0, 2, 3, 5, IGNORE_INDEX], np.uint8)
    labels = classes[rng.integers(0, len(classes), (97, 131))]
    out = resize_labels(labels, size)
    assert out.shape == (size[1], size[0])
    assert set(np.unique(out)) <= set(classes.tolist())


def test_integer_downscale_picks_pixel_centres():
    labels = np.arange(16, dtype=np.uint8).reshape(4, 4)
    np.testing.assert_array_equal(resize_labels(labels, (2, 2)), [[5, 7], [13, 15]])


def test_image_area_downscale_averages():
    image = np.zeros((4, 4, 3), np.uint8)
    image[:2, :2] = 200
    out = resize_image(image, (2, 2))
    assert out[0, 0, 0] == 200 and out[1, 1, 0] == 0


def test_world_scaling_and_capture_keep_class_set():
    rng = np.random.default_rng(1)
    labels = rng.integers(0, 6, (300, 300)).astype(np.uint8)
    labels[:10] = IGNORE_INDEX
    image = rng.integers(0, 255, (300, 300, 3)).astype(np.uint8)
    img2, lab2 = scale_world_arrays(image, labels, 0.37)
    valid = set(range(6)) | {IGNORE_INDEX}
    assert set(np.unique(lab2)) <= valid
    world = World(img2, lab2, 1.0, ClassSet(POTSDAM_CLASSES, POTSDAM_COLOURS))
    camera = Camera(CameraConfig(altitude_m=20.0, resolution_px=(48, 48)))
    for pose in [(25, 25, 20), (60.3, 40.7, 20), (80, 80, 20)]:
        _, lab, _ = camera.capture(world, pose)
        assert set(np.unique(lab)) <= valid
