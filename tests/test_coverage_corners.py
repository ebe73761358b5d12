"""The coverage-corners benchmark (benchmarks/coverage_corners.py): mirrored poses, class shares, and the runs it
refuses."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from omegaconf import OmegaConf

from tests.conftest import PROJECT_ROOT, compose_params

_spec = importlib.util.spec_from_file_location("coverage_corners", PROJECT_ROOT / "benchmarks" / "coverage_corners.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def test_the_mirrored_corners_are_every_corner_a_mission_starts_from() -> None:
    from ippal.mission.config import CORNERS

    assert set(bench.MIRRORS) == set(CORNERS) - {"centre"}
    poses = np.array([[10.0, 20.0, 30.0], [95.0, 5.0, 30.0]])
    np.testing.assert_array_equal(bench.mirrored(poses, (100.0, 50.0), "top_left"), poses)
    np.testing.assert_array_equal(bench.mirrored(poses, (100.0, 50.0), "top_right"), [[90, 20, 30], [5, 5, 30]])
    np.testing.assert_array_equal(bench.mirrored(poses, (100.0, 50.0), "bottom_right"), [[90, 30, 30], [5, 45, 30]])
    np.testing.assert_array_equal(bench.mirrored(poses, (100.0, 50.0), "bottom_left"), [[10, 30, 30], [95, 45, 30]])
    assert bench.mirrored(poses, (100.0, 50.0), "top_right") is not poses


def test_class_shares_leave_ignore_out() -> None:
    labels = np.array([[0, 0, 1, 255], [2, 0, 255, 255]], np.uint8)
    assert bench.class_shares(labels, ["a", "b", "c", "d"], 255) == {"a": 0.6, "b": 0.2, "c": 0.2, "d": 0.0}


def test_the_union_of_footprints() -> None:
    from ippal.config.params import typed_section
    from ippal.uav.camera import Camera, CameraConfig

    params = compose_params(["experiment=tiny"])
    camera = Camera(typed_section(params, "uav.camera", CameraConfig))
    world = type("W", (), {"labels": np.zeros((400, 400), np.uint8), "gsd_m": 0.5, "size_px": (400, 400)})
    z = camera.config.altitude_m
    (fw, fh) = camera.footprint_size_px(0.5, z)
    one = bench.seen(np.array([[50.0, 50.0, z]]), camera, world)
    assert one.sum() == fw * fh
    twice = bench.seen(np.array([[50.0, 50.0, z], [50.0, 50.0, z]]), camera, world)
    np.testing.assert_array_equal(one, twice)  # a union, not a count


@pytest.mark.parametrize("overrides", [["planner=cmaes"], ["planner=coverage", "mission.start=top_right"]])
def test_a_coverage_run_from_top_left_is_needed(tmp_path, overrides) -> None:
    OmegaConf.save(compose_params(["experiment=tiny", *overrides]), tmp_path / "params.yaml")
    with pytest.raises(SystemExit, match="--corners needs a coverage run from top_left"):
        bench.coverage_run(tmp_path)


def test_a_folder_without_params_is_named(tmp_path) -> None:
    with pytest.raises(SystemExit, match="params.yaml: not found"):
        bench.coverage_run(tmp_path)
