import numpy as np
import pytest

from ippal.planning.coverage import CoveragePlanner
from ippal.planning.random_walk import GlobalRandomWalk, LocalRandomWalk
from tests.planning.helpers import FOOTPRINT, context, simulate


def test_coverage_spacing_orientation_and_corner():
    planner = CoveragePlanner(step_fp=[1.0, 0.5])
    poses, _ = simulate(planner, context(budget=1e6, mission=0))
    xs, ys = np.unique(poses[:, 0].round(6)), np.unique(poses[:, 1].round(6))
    assert np.diff(xs).max() <= FOOTPRINT[0] + 1e-6 and np.diff(ys).max() <= FOOTPRINT[0] + 1e-6
    assert len(poses) == len(xs) * len(ys), "every lattice point exactly once"
    assert poses[1][1] == poses[0][1], "even missions sweep rows (constant y first)"
    odd, _ = simulate(CoveragePlanner(step_fp=[1.0, 1.0]), context(budget=1e6, mission=1))
    assert odd[1][0] == odd[0][0], "odd missions sweep columns"
    from_corner, _ = simulate(CoveragePlanner([1.0]), context(budget=1e6), start=(304.0, 304.0))
    np.testing.assert_allclose(from_corner[0][:2], [304.0, 304.0])


def test_coverage_with_half_footprint_steps_uses_the_second_mission_step():
    poses, _ = simulate(CoveragePlanner([1.0, 0.5]), context(budget=1e6, mission=1))
    assert np.diff(np.unique(poses[:, 1].round(6))).max() <= 16.0 + 1e-6


@pytest.mark.parametrize("planner", [CoveragePlanner(), LocalRandomWalk(), GlobalRandomWalk()])
def test_budget_and_bounds_are_respected(planner):
    poses, _ = simulate(planner, context(budget=150.0))
    assert len(poses) >= 3  # the simulator asserts bounds and budget at every step


@pytest.mark.parametrize("make", [LocalRandomWalk, GlobalRandomWalk])
def test_random_walks_are_deterministic_under_a_seed(make):
    a, _ = simulate(make(), context(budget=200.0, seed=4))
    b, _ = simulate(make(), context(budget=200.0, seed=4))
    c, _ = simulate(make(), context(budget=200.0, seed=5))
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_local_random_walk_steps_along_axes():
    poses, _ = simulate(LocalRandomWalk(step_fp=0.5), context(budget=300.0, seed=1))
    steps = np.diff(poses[:, :2], axis=0)
    assert np.all((np.abs(steps) < 1e-9).sum(axis=1) == 1), "exactly one axis changes per step"
    assert np.all(np.abs(steps).max(axis=1) <= 16.0 + 1e-9)


def test_global_random_walk_radius():
    poses, _ = simulate(GlobalRandomWalk(0.5, 1.0), context(budget=400.0, seed=2))
    radii = np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1)
    assert radii.min() >= 16.0 - 1e-9 and radii.max() <= 32.0 + 1e-9


def test_bad_hyperparameters():
    with pytest.raises(ValueError):
        CoveragePlanner(step_fp=[0.0])
    with pytest.raises(ValueError):
        GlobalRandomWalk(2.0, 1.0)
