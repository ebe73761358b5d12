"""A mission shows a bar over its flight-time budget where bars are enabled, and log lines either way."""

from __future__ import annotations

import functools
import logging

import numpy as np
import pytest

from ippal.acquisition.uncertainty import PredictiveEntropy
from ippal.core.progress import PROGRESS_ENV, Progress
from ippal.learning.inference import InferenceConfig
from ippal.learning.models import NetworkSpec, new_checkpoint
from ippal.mapping.grid import Grid
from ippal.mapping.terrain import TerrainMap
from ippal.mission import runner
from ippal.mission.config import MissionConfig
from ippal.mission.perception import Perception
from ippal.planning.base import MissionContext
from ippal.planning.coverage import CoveragePlanner
from ippal.uav.camera import Camera, CameraConfig
from ippal.uav.flight import DynamicsConfig
from ippal.world.synthetic.generator import generate_world

SPEC = NetworkSpec.from_config({"_target_": "ippal.learning.unet.UNet", "base": 4})
BUDGET_S = 60.0


@pytest.fixture(scope="module")
def setting():
    world = generate_world("riverton", (320, 320), 0.5, seed=3)
    camera = Camera(CameraConfig(altitude_m=8.0, resolution_px=(16, 16)))
    return world, camera, new_checkpoint(SPEC, world.classes.names, seed=0)


def fly(setting) -> runner.FlightLog:
    world, camera, checkpoint = setting
    acquisition = PredictiveEntropy()
    perception = Perception(checkpoint, InferenceConfig(method="deterministic"), acquisition, seed=0)
    grid = Grid.for_world(world.size_m, 1.0)
    context = MissionContext(
        camera.pose_bounds(world.size_m),
        camera.config.altitude_m,
        camera.footprint_size_m(),
        DynamicsConfig(),
        grid,
        BUDGET_S,
        0,
        np.random.default_rng(0),
    )
    tmap = TerrainMap(grid, world.classes.num_classes, (acquisition.layer,))
    prior = acquisition.prior_for(world.classes.num_classes)
    planner = CoveragePlanner()
    cfg = MissionConfig(budget_s=BUDGET_S)
    return runner.fly(
        world, camera, context, planner, perception, tmap, cfg, acquisition.layer, prior, label="mission 7"
    )


def test_mission_bar_only_where_enabled(setting, capfd, monkeypatch):
    monkeypatch.setenv(PROGRESS_ENV, "1")
    # Redraw on every update: a fast mission would otherwise end within tqdm's first refresh interval.
    monkeypatch.setattr(runner, "Progress", functools.partial(Progress, refresh_s=0.0))
    log = fly(setting)
    out, err = capfd.readouterr()
    assert len(log.poses) > 3 and out == ""
    assert "mission 7:" in err and f"/{BUDGET_S:.0f} s" in err and "images=" in err
    monkeypatch.setenv(PROGRESS_ENV, "0")
    again = fly(setting)
    assert len(again.poses) == len(log.poses), "progress output does not change the mission"
    assert capfd.readouterr() == ("", "")


def test_mission_logs_progress_lines_without_a_bar(setting, caplog, monkeypatch):
    monkeypatch.setenv(PROGRESS_ENV, "0")
    monkeypatch.setattr(runner, "Progress", functools.partial(Progress, every_s=0.0))  # a line per image
    with caplog.at_level(logging.INFO, logger="ippal"):
        log = fly(setting)
    lines = [r.getMessage() for r in caplog.records if r.name == "ippal.mission.runner"]
    assert len(lines) == len(log.poses)
    assert lines[0].startswith(f"mission 7: 0 of {BUDGET_S:.0f} s flown, 1 images, ")
    flown = BUDGET_S - log.budget_left_s[-1]
    assert lines[-1].startswith(f"mission 7: {flown:.0f} of {BUDGET_S:.0f} s flown, {len(log.poses)} images, ")
