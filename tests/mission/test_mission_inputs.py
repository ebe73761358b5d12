"""Bad mission input ends with a message naming the key, the value and what is allowed."""

import numpy as np
import pytest

from ippal.config.structured import build
from ippal.config.targets import instantiate
from ippal.core.errors import ConfigError, IppalError
from ippal.mission.config import MissionConfig
from ippal.mission.runner import start_pose
from ippal.planning.base import Planner
from ippal.uav.camera import Camera, CameraConfig
from ippal.world.classes import POTSDAM_CLASSES, POTSDAM_COLOURS, ClassSet
from ippal.world.world import World
from tests.conftest import compose_params


def world(w=200, h=100):
    return World(
        np.zeros((h, w, 3), np.uint8), np.zeros((h, w), np.uint8), 0.5, ClassSet(POTSDAM_CLASSES, POTSDAM_COLOURS)
    )


def test_budget_too_small_for_one_image():
    with pytest.raises(ConfigError, match="mission.budget_s.*at least the time to take one image"):
        build(MissionConfig, {"budget_s": 1.0, "capture_time_s": 2.0}, "mission")
    with pytest.raises(ConfigError, match="mission.budget_s' = 0.0: expected a positive"):
        build(MissionConfig, {"budget_s": 0}, "mission")


def test_start_poses():
    cam = Camera(CameraConfig(altitude_m=16.0))
    np.testing.assert_allclose(start_pose(MissionConfig(start="top_left"), cam, world()), [16, 16, 16])
    np.testing.assert_allclose(start_pose(MissionConfig(start="bottom_right"), cam, world()), [84, 34, 16])
    np.testing.assert_allclose(start_pose(MissionConfig(start=(1.0, 1.0)), cam, world()), [16, 16, 16])
    with pytest.raises(IppalError, match=r"'mission.start' = \[500.0, 10.0\]: the start pose lies outside"):
        start_pose(MissionConfig(start=(500.0, 10.0)), cam, world())
    with pytest.raises(ConfigError, match="mission.start.*one of"):
        build(MissionConfig, {"start": "middle"}, "mission")


def test_unknown_planner_lists_the_valid_ones():
    with pytest.raises(ConfigError, match="(?s)planner/teleport.*Available options in 'planner'") as info:
        compose_params(["planner=teleport"])
    assert "coverage" in str(info.value) and "global_random" in str(info.value)
    with pytest.raises(ConfigError, match="planner._target_.*valid planner choices: .*coverage.*local_random"):
        instantiate({"_target_": "ippal.planning.teleport.Teleport"}, "planner", "planner", Planner)
    with pytest.raises(ConfigError, match="planner.steps.*one of the parameters of CoveragePlanner: step_fp"):
        instantiate({"_target_": "ippal.planning.coverage.CoveragePlanner", "steps": 3}, "planner", "planner", Planner)


def test_unknown_acquisition_lists_the_valid_ones():
    with pytest.raises(ConfigError, match="(?s)acquisition/magic.*Available options in 'acquisition'") as info:
        compose_params(["acquisition=magic"])
    assert "bald_mc" in str(info.value) and "novelty" in str(info.value)
