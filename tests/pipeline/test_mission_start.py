"""The map a mission starts from, and the unobserved prior each of its decisions uses."""

from __future__ import annotations

import numpy as np
import pytest

from ippal.acquisition.controls import RandomScore, UniformScore
from ippal.core.imageset import ImageSet
from ippal.learning.inference import InferenceConfig
from ippal.learning.models import NetworkSpec, new_checkpoint
from ippal.mapping.grid import Grid, MappingConfig
from ippal.mapping.prior import UnobservedPrior
from ippal.mapping.terrain import TerrainMap
from ippal.mission import runner
from ippal.mission.config import MissionConfig
from ippal.mission.perception import Perception
from ippal.pipeline.mission import initial_map
from ippal.planning.base import MissionContext, PlannerState
from ippal.planning.frontier import FrontierPlanner
from ippal.uav.camera import Camera, CameraConfig
from ippal.uav.flight import DynamicsConfig
from ippal.world.synthetic.generator import generate_world

SPEC = NetworkSpec.from_config({"_target_": "ippal.learning.unet.UNet", "base": 4, "dropout": 0.5})
MC = InferenceConfig("mc_dropout", samples=2)


@pytest.fixture(scope="module")
def setting():
    world = generate_world("riverton", (320, 320), 0.5, seed=3)
    camera = Camera(CameraConfig(altitude_m=8.0, resolution_px=(16, 16)))
    return world, camera, new_checkpoint(SPEC, world.classes.names, seed=0)


def earlier_images(world, camera, poses) -> ImageSet:
    images = np.stack([camera.capture(world, np.array([x, y, 8.0]))[0] for x, y in poses])
    return ImageSet(images, None, [{"pose": [x, y, 8.0]} for x, y in poses])


@pytest.mark.parametrize("informed", [True, False])
def test_informed_prior_false_starts_from_an_empty_map_training_counts_included(setting, informed):
    world, camera, checkpoint = setting
    perception = Perception(checkpoint, MC, RandomScore(), seed=0)
    grid = Grid.for_world(world.size_m, 1.0)
    footprint = camera.footprint_size_m()
    earlier = earlier_images(world, camera, [(20.0, 20.0), (60.0, 40.0), (120.0, 100.0)])
    classes = world.classes.num_classes
    tmap = initial_map(
        perception, earlier, grid, footprint, "uncertainty", MappingConfig(informed_prior=informed), classes
    )
    if informed:
        # Each earlier image counted once in T under its footprint, its predictions fused.
        rect = grid.footprint(120.0, 100.0, footprint)
        assert int(tmap.train_counts.max()) >= 1 and (tmap.train_counts[rect.slices] >= 1).all()
        assert int(tmap.train_counts.sum()) == 3 * rect.width * rect.height  # no overlap between the three
        assert (tmap.hits > 0).sum() == 3 * rect.width * rect.height and tmap.means["uncertainty"].max() > 0
    else:
        assert not tmap.train_counts.any() and not tmap.hits.any() and not tmap.means["uncertainty"].any()
        assert not tmap.updates and tmap.logodds.tiles_allocated == 0
    # Without earlier images both start empty.
    empty = initial_map(
        perception,
        ImageSet(earlier.images[:0], None, []),
        grid,
        footprint,
        "uncertainty",
        MappingConfig(informed_prior=informed),
        classes,
    )
    assert not empty.train_counts.any() and not empty.hits.any()


class RecordingFrontier(FrontierPlanner):
    """The frontier planner, recording each decision's prior next to a brute-force quantile of the map."""

    def __init__(self, quantile: float) -> None:
        super().__init__()
        self.quantile = quantile
        self.seen: list[tuple[float, float]] = []

    def next_pose(self, state: PlannerState):
        observed = state.maps.means[state.score_name][state.maps.hits > 0]
        self.seen.append((state.unobserved_prior, float(np.quantile(observed, self.quantile))))
        return super().next_pose(state)


@pytest.mark.parametrize("acquisition", [RandomScore(), UniformScore()], ids=["random", "uniform"])
def test_every_decision_uses_the_quantile_of_the_map_at_that_moment(setting, acquisition):
    world, camera, checkpoint = setting
    inference = MC if isinstance(acquisition, RandomScore) else InferenceConfig("deterministic")
    perception = Perception(checkpoint, inference, acquisition, seed=0)
    acquisition.start_mission(11)
    grid = Grid.for_world(world.size_m, 1.0)
    context = MissionContext(
        camera.pose_bounds(world.size_m),
        8.0,
        camera.footprint_size_m(),
        DynamicsConfig(),
        grid,
        60.0,
        0,
        np.random.default_rng(0),
    )
    tmap = TerrainMap(grid, world.classes.num_classes, (acquisition.layer,))
    planner = RecordingFrontier(0.9)
    log = runner.fly(
        world,
        camera,
        context,
        planner,
        perception,
        tmap,
        MissionConfig(budget_s=60.0),
        acquisition.layer,
        UnobservedPrior(0.1, 0.9),
    )
    assert len(planner.seen) >= 3 and len(log.priors) == len(planner.seen)
    used, expected = np.array(planner.seen).T
    np.testing.assert_allclose(used, expected, rtol=1e-6)
    np.testing.assert_allclose(log.priors, used)
    if isinstance(acquisition, UniformScore):
        np.testing.assert_allclose(used, 0.01, rtol=1e-6)
    else:
        assert np.ptp(used) > 0  # it follows the map as images are fused
        assert used.max() < 0.1  # on the scale of this network's BALD, not the fixed prior's


def test_the_mission_stage_seeds_the_random_control_per_mission(tmp_path, monkeypatch):
    """``start_mission`` gets derive_seed(seed, "acquisition", i) before any image is scored, so a mission
    with acquisition=random repeats exactly and another experiment seed draws other scores."""
    from ippal.core.seeding import derive_seed
    from ippal.pipeline import mission, pretrain, tile_dataset
    from tests.conftest import compose_params

    params = compose_params(["experiment=tiny", "tracking.enabled=false", "acquisition=random"])
    tile_dataset.run(params, tmp_path)
    pretrain.run(params, tmp_path)
    calls: list[tuple[str, int]] = []
    real_start, real_score = RandomScore.start_mission, RandomScore.score

    def start(self, seed):
        calls.append(("start", int(seed)))
        real_start(self, seed)

    def score(self, prediction):
        calls.append(("score", self.bald_pixels))
        return real_score(self, prediction)

    monkeypatch.setattr(RandomScore, "start_mission", start)
    monkeypatch.setattr(RandomScore, "score", score)

    def fly(overrides=()):
        calls.clear()
        mission.run(
            compose_params(["experiment=tiny", "tracking.enabled=false", "acquisition=random", *overrides]), tmp_path, 0
        )
        return np.load(tmp_path / "data/missions/mission_00/maps/uncertainty.npy")

    first = fly()
    # The constructor's start (seed 0), then the mission's, then scores: the first with no BALD seen yet.
    assert [c for c in calls if c[0] == "start"][-1] == ("start", derive_seed(0, "acquisition", 0))
    assert calls.index(("start", derive_seed(0, "acquisition", 0))) < calls.index(("score", 0))
    np.testing.assert_array_equal(fly(), first)
    assert not np.array_equal(fly(["seed=1"]), first)
