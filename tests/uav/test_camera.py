import math

import numpy as np
import pytest

from ippal.core.errors import IppalError
from ippal.uav.camera import Camera, CameraConfig, PoseOutOfBounds
from ippal.uav.flight import DynamicsConfig, flight_time
from ippal.uav.sampling import sample_poses
from ippal.world.classes import POTSDAM_CLASSES, POTSDAM_COLOURS, ClassSet
from ippal.world.world import World


def make_world(w=400, h=300, gsd=0.5):
    ys, xs = np.mgrid[0:h, 0:w]
    labels = ((xs // 50 + ys // 50) % 6).astype(np.uint8)
    image = np.stack([xs % 256, ys % 256, (xs + ys) % 256], axis=2).astype(np.uint8)
    return World(image, labels, gsd, ClassSet(POTSDAM_CLASSES, POTSDAM_COLOURS))


def test_footprint_geometry_closed_form():
    cam = Camera(CameraConfig(altitude_m=30.0, fov_deg=(90.0, 60.0), resolution_px=(64, 48)))
    fw, fh = cam.footprint_size_m()
    assert fw == pytest.approx(60.0)
    assert fh == pytest.approx(2 * 30 * math.tan(math.radians(30)))
    assert cam.footprint_size_px(0.15) == (400, round(fh / 0.15))
    assert cam.footprint_size_m(15.0)[0] == pytest.approx(30.0)


def test_capture_crops_the_footprint_exactly():
    world = make_world()
    cam = Camera(CameraConfig(altitude_m=10.0, fov_deg=(90.0, 90.0), resolution_px=(40, 40)))
    fp, used = cam.footprint((50.0, 40.0, 10.0), world.gsd_m, world.size_px)
    assert (fp.x0, fp.y0, fp.width, fp.height) == (80, 60, 40, 40)
    image, labels, used = cam.capture(world, (50.0, 40.0, 10.0))
    np.testing.assert_array_equal(image, world.image[60:100, 80:120])
    np.testing.assert_array_equal(labels, world.labels[60:100, 80:120])
    np.testing.assert_allclose(used, (50.0, 40.0, 10.0))


def test_out_of_bounds_clip_and_reject():
    world = make_world()
    clip = Camera(CameraConfig(altitude_m=10.0, out_of_bounds="clip"))
    fp, used = clip.footprint((1.0, 149.0, 10.0), world.gsd_m, world.size_px)
    assert fp.x0 == 0 and fp.y1 == 300
    np.testing.assert_allclose(used, (10.0, 140.0, 10.0))
    reject = Camera(CameraConfig(altitude_m=10.0, out_of_bounds="reject"))
    with pytest.raises(PoseOutOfBounds, match="outside the world"):
        reject.footprint((1.0, 149.0, 10.0), world.gsd_m, world.size_px)


def test_footprint_larger_than_world():
    world = make_world(100, 80)
    cam = Camera(CameraConfig(altitude_m=50.0))
    with pytest.raises(IppalError, match="larger than world"):
        cam.check_fits(world)


def test_sampled_poses_keep_footprint_inside_region():
    cam = Camera(CameraConfig(altitude_m=10.0))
    poses = sample_poses(cam, (0, 0, 100, 60), 500, np.random.default_rng(0))
    assert poses[:, 0].min() >= 10 and poses[:, 0].max() <= 90
    assert poses[:, 1].min() >= 10 and poses[:, 1].max() <= 50
    with pytest.raises(IppalError, match="smaller than one camera footprint"):
        sample_poses(cam, (0, 0, 15, 60), 1, np.random.default_rng(0))


def test_flight_time_trapezoid_and_triangle():
    dyn = DynamicsConfig(max_velocity_mps=2.0, max_acceleration_mps2=2.0)
    origin = np.zeros(3)
    # Trapezoid (d >= v^2/a = 2 m): t = d/v + v/a.
    assert flight_time(origin, np.array([30.0, 0, 0]), dyn) == pytest.approx(16.0)
    assert flight_time(origin, np.array([30.0, 40.0, 0]), dyn) == pytest.approx(26.0)
    # Triangle: t = 2 sqrt(d/a); both profiles agree at the switch distance.
    assert flight_time(origin, np.array([0.5, 0, 0]), dyn) == pytest.approx(1.0)
    assert flight_time(origin, np.array([2.0, 0, 0]), dyn) == pytest.approx(2.0)
    assert flight_time(origin, origin, dyn) == 0.0
    goals = np.array([[30.0, 0, 0], [0.5, 0, 0]])
    np.testing.assert_allclose(flight_time(origin, goals, dyn), [16.0, 1.0])
