"""Map-based planners on toy maps: they find the uncertain region, avoid trained ground, respect the
budget and the bounds, and are deterministic under a seed."""

import numpy as np
import pytest

from ippal.mapping.grid import CellRect
from ippal.mapping.terrain import Observation, TerrainMap, compact_counts
from ippal.planning.base import PlannerState
from ippal.planning.cmaes_planner import CMAESPlanner
from ippal.planning.frontier import FrontierPlanner
from ippal.planning.local import LocalPlanner
from ippal.planning.mcts import MCTSPlanner
from ippal.planning.objective import Objective
from tests.planning.helpers import context, simulate

MAP_PLANNERS = {
    "local": lambda: LocalPlanner(),
    "frontier": lambda: FrontierPlanner(),
    "cmaes": lambda: CMAESPlanner(maxiter=15),
    "mcts": lambda: MCTSPlanner(simulations=150),
}


def blob(grid, centre_m, sigma_m=50.0, floor=0.01):
    ys, xs = np.mgrid[0 : grid.height, 0 : grid.width]
    cx, cy = centre_m[0] / grid.cell_m, centre_m[1] / grid.cell_m
    d2 = ((xs + 0.5 - cx) ** 2 + (ys + 0.5 - cy) ** 2) * grid.cell_m**2
    return (floor + np.exp(-d2 / (2 * sigma_m**2))).astype(np.float32)


def mapped(ctx, truth, trained=None):
    """A map that has seen everything once (an informed prior), with optional training counts."""
    tmap = TerrainMap(ctx.grid, 2)
    full = CellRect(0, 0, ctx.grid.width, ctx.grid.height)
    tmap.fuse(Observation(full, np.full((2, *ctx.grid.shape), 0.5, np.float32), {"uncertainty": truth}, False))
    if trained is not None:
        tmap.train_counts = compact_counts(tmap.train_counts + trained)
    return tmap


@pytest.mark.parametrize("name", list(MAP_PLANNERS))
def test_goes_to_the_single_uncertain_region(name):
    ctx = context(size_m=(320.0, 320.0), budget=400.0, seed=1)
    target = np.array([240.0, 230.0])
    truth = blob(ctx.grid, target)
    poses, _ = simulate(MAP_PLANNERS[name](), ctx, truth, start=(30.0, 30.0), tmap=mapped(ctx, truth))
    closest = np.linalg.norm(poses[:, :2] - target, axis=1).min()
    assert closest < 40.0, f"{name} never came within 40 m of the uncertain region (closest {closest:.0f} m)"


@pytest.mark.parametrize("name", list(MAP_PLANNERS))
def test_prefers_untrained_ground_of_equal_uncertainty(name):
    ctx = context(size_m=(320.0, 320.0), budget=120.0, seed=2)
    west, east = np.array([100.0, 160.0]), np.array([220.0, 160.0])
    truth = np.maximum(blob(ctx.grid, west, 35.0), blob(ctx.grid, east, 35.0))
    trained = np.zeros(ctx.grid.shape, np.int32)
    trained[:, : ctx.grid.width // 2] = 3  # the western half is fully trained
    poses, _ = simulate(MAP_PLANNERS[name](), ctx, truth, start=(160.0, 160.0), tmap=mapped(ctx, truth, trained))
    first_moves = poses[1:4, 0] - 160.0
    assert (first_moves > 0).mean() > 0.5, f"{name} went west to trained ground: {poses[:4, :2].tolist()}"


@pytest.mark.parametrize("name", list(MAP_PLANNERS))
def test_budget_bounds_and_determinism(name):
    ctx = context(size_m=(256.0, 192.0), budget=200.0, seed=3)
    truth = blob(ctx.grid, (200.0, 150.0))
    a, _ = simulate(MAP_PLANNERS[name](), ctx, truth, tmap=mapped(ctx, truth))
    b, _ = simulate(
        MAP_PLANNERS[name](), context(size_m=(256.0, 192.0), budget=200.0, seed=3), truth, tmap=mapped(ctx, truth)
    )
    np.testing.assert_array_equal(a, b)
    assert len(a) >= 3


def test_cmaes_never_scores_below_its_greedy_initialisation():
    ctx = context(size_m=(320.0, 320.0), budget=300.0, seed=4)
    rng = np.random.default_rng(0)
    truth = (rng.random(ctx.grid.shape) ** 4).astype(np.float32)
    planner = CMAESPlanner(maxiter=20)
    tmap = mapped(ctx, truth)
    planner.reset(ctx)
    pose = np.array([30.0, 30.0, 16.0])
    for step in range(6):
        goal = planner.next_pose(PlannerState(pose, 300.0, tmap, "uncertainty", 0.0, None, step))
        assert planner.last["value"] >= planner.last["greedy_value"] - 1e-12
        assert goal is not None
        pose = goal


def test_objective_block_sums_and_forward_simulation():
    ctx = context(size_m=(128.0, 128.0), cell=1.0)
    rng = np.random.default_rng(5)
    truth = rng.random(ctx.grid.shape).astype(np.float32)
    tmap = mapped(ctx, truth, trained=rng.integers(0, 3, ctx.grid.shape).astype(np.int32))
    obj = Objective(tmap, "uncertainty", 0.0, (32.0, 32.0))
    assert obj.block_m == 2.0
    xy = np.array([[40.0, 50.0], [64.0, 64.0], [17.0, 99.0]])  # 17 m: footprint edges inside a block
    for (x, y), s, t in zip(xy, obj.score_sums(xy), obj.train_sums(xy), strict=True):
        rows, cols = slice(round(y - 16), round(y + 16)), slice(round(x - 16), round(x + 16))
        assert s == pytest.approx(float(truth[rows, cols].sum()), rel=0.03)
        assert t == pytest.approx(float(tmap.train_counts[rows, cols].sum()), rel=0.03)
        assert obj.gain_at(x, y) == pytest.approx(s / (t + 1), rel=1e-9)
    # Block-aligned footprints are exact.
    assert obj.score_sums(np.array([40.0, 50.0]))[()] == pytest.approx(float(truth[34:66, 24:56].sum()), rel=1e-6)
    # Forward simulation: a second image 16 m east overlaps half of the first footprint.
    assert obj.overlap_cells(np.array([40.0, 50.0]), np.array([56.0, 50.0])) == pytest.approx(16 * 32)
    values = obj.path_values(np.array([0.0, 0.0]), np.array([[[40.0, 50.0], [56.0, 50.0]]]), np.array([[1.0, 1.0]]))
    assert values[0, 1] == pytest.approx(obj.gains(np.array([56.0, 50.0]), 16 * 32) / 2.0)


def test_incremental_block_sums_follow_fusions():
    ctx = context(size_m=(128.0, 128.0), cell=1.0)
    tmap = TerrainMap(ctx.grid, 2)
    obj = Objective(tmap, "uncertainty", 0.5, (32.0, 32.0))
    before = obj.score_sums(np.array([64.0, 64.0]))[()]
    assert before == pytest.approx(0.5 * 32 * 32)  # unobserved: the prior everywhere
    rect = ctx.grid.footprint(64.0, 64.0, (32.0, 32.0))
    tmap.fuse(Observation(rect, np.full((2, 32, 32), 0.5, np.float32), {"uncertainty": np.full((32, 32), 2.0)}, True))
    obj.sync()
    assert obj.score_sums(np.array([64.0, 64.0]))[()] == pytest.approx(2.0 * 32 * 32)
    assert obj.train_sums(np.array([64.0, 64.0]))[()] == pytest.approx(32 * 32)
    fresh = Objective(tmap, "uncertainty", 0.5, (32.0, 32.0))
    np.testing.assert_allclose(fresh.maps.score_sat.table, obj.maps.score_sat.table)


def test_a_new_unobserved_prior_gives_the_sums_of_an_objective_built_with_it():
    """The prior may change at every decision (acquisition.prior_quantile): observed sums stay, unobserved
    cells count with the new prior, as if the objective had been built with it."""
    ctx = context(size_m=(128.0, 128.0), cell=1.0)
    tmap = TerrainMap(ctx.grid, 2)
    rect = ctx.grid.footprint(64.0, 64.0, (32.0, 32.0))
    tmap.fuse(Observation(rect, np.full((2, 32, 32), 0.5, np.float32), {"uncertainty": np.full((32, 32), 2.0)}, True))
    obj = Objective(tmap, "uncertainty", 0.5, (32.0, 32.0))
    # A fixed prior: the block sums are those of the score layer, to the last bit (paths as before issue 12).
    direct = tmap.score_layer("uncertainty", 0.5).astype(np.float64)
    b = obj.maps.block
    np.testing.assert_array_equal(obj.maps.score, direct.reshape(128 // b, b, 128 // b, b).sum(axis=(1, 3)))
    obj.sync(0.5)  # the same prior again: nothing recomputed
    np.testing.assert_array_equal(obj.maps.score, direct.reshape(128 // b, b, 128 // b, b).sum(axis=(1, 3)))
    half_seen = np.array([80.0, 64.0])  # 16 x 32 observed cells at 2.0, 16 x 32 unobserved
    assert obj.score_sums(half_seen)[()] == pytest.approx(2.0 * 512 + 0.5 * 512)
    obj.sync(0.01)
    assert obj.score_sums(half_seen)[()] == pytest.approx(2.0 * 512 + 0.01 * 512)
    assert obj.score_sums(np.array([64.0, 64.0]))[()] == pytest.approx(2.0 * 1024)  # fully observed: unchanged
    fresh = Objective(tmap, "uncertainty", 0.01, (32.0, 32.0))
    np.testing.assert_allclose(obj.maps.score_sat.table, fresh.maps.score_sat.table)
    # A new prior and a new image in one sync.
    tmap.fuse(Observation(rect, np.full((2, 32, 32), 0.5, np.float32), {"uncertainty": np.zeros((32, 32))}, True))
    obj.sync(3.0)
    np.testing.assert_allclose(
        obj.maps.score_sat.table, Objective(tmap, "uncertainty", 3.0, (32.0, 32.0)).maps.score_sat.table
    )
