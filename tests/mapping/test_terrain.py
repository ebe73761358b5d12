import numpy as np
import pytest

from ippal.mapping.grid import CellRect, Grid
from ippal.mapping.sums import SummedArea
from ippal.mapping.terrain import Observation, TerrainMap, logit


def test_grid_footprint_cells():
    grid = Grid.for_world((100.0, 60.0), 2.0)
    assert grid.shape == (30, 50)
    assert grid.footprint(20.0, 20.0, (16.0, 16.0)) == CellRect(6, 6, 14, 14)
    assert grid.footprint(2.0, 2.0, (16.0, 16.0)) == CellRect(0, 0, 5, 5)  # clipped at the world edge


def test_log_odds_fusion_closed_form():
    grid = Grid(1.0, 4, 4)
    tmap = TerrainMap(grid, 3)
    rect = CellRect(0, 0, 2, 2)
    probs = np.zeros((3, 2, 2), np.float32)
    probs[0], probs[1], probs[2] = 0.7, 0.2, 0.1
    for _ in range(2):
        tmap.fuse(Observation(rect, probs, {"uncertainty": np.zeros((2, 2))}, training=False))
    l0 = logit(1 / 3)
    expected = l0 + 2 * (logit(0.7) - l0)
    assert tmap.logodds[0, 0, 0] == pytest.approx(expected, rel=1e-5)
    assert tmap.logodds[0, 3, 3] == pytest.approx(l0)  # untouched cells keep the uniform prior
    assert tmap.probabilities()[0, 0, 0] == pytest.approx(1 / (1 + np.exp(-expected)), rel=1e-5)
    assert tmap.semantics()[0, 0] == 0


def test_fusion_order_does_not_matter():
    grid = Grid(1.0, 3, 3)
    rng = np.random.default_rng(0)
    obs = [
        Observation(
            CellRect(0, 0, 3, 3),
            rng.dirichlet(np.ones(4), (3, 3)).transpose(2, 0, 1).astype(np.float32),
            {"uncertainty": rng.random((3, 3))},
            training=bool(k % 2),
        )
        for k in range(4)
    ]
    a, b = TerrainMap(grid, 4), TerrainMap(grid, 4)
    for o in obs:
        a.fuse(o)
    for o in reversed(obs):
        b.fuse(o)
    np.testing.assert_allclose(a.logodds, b.logodds, rtol=1e-5)
    np.testing.assert_allclose(a.means["uncertainty"], b.means["uncertainty"], rtol=1e-5)


def test_running_mean_hits_and_training_counts():
    grid = Grid(1.0, 4, 4)
    tmap = TerrainMap(grid, 2)
    probs = np.full((2, 4, 4), 0.5, np.float32)
    values = [0.2, 0.5, 0.8]
    for k, v in enumerate(values):
        tmap.fuse(Observation(CellRect(0, 0, 4, 4), probs, {"uncertainty": np.full((4, 4), v)}, training=k == 1))
    assert tmap.means["uncertainty"][2, 2] == pytest.approx(np.mean(values))
    assert tmap.hits[2, 2] == 3 and tmap.train_counts[2, 2] == 1
    layer = tmap.score_layer("uncertainty", unobserved=0.9)
    assert layer[0, 0] == pytest.approx(0.5)


def test_prediction_is_area_resampled_onto_cells():
    grid = Grid(2.0, 4, 4)
    tmap = TerrainMap(grid, 2)
    scores = np.zeros((8, 8), np.float32)
    scores[:4, :4] = 1.0  # top-left quarter of an 8 px image -> top-left quarter of a 4-cell footprint
    probs = np.full((2, 8, 8), 0.5, np.float32)
    tmap.fuse(Observation(CellRect(0, 0, 4, 4), probs, {"uncertainty": scores}, training=True))
    np.testing.assert_allclose(tmap.means["uncertainty"][:2, :2], 1.0)
    np.testing.assert_allclose(tmap.means["uncertainty"][2:, 2:], 0.0)
    assert tmap.hits.sum() == 16, "every cell gets exactly one update (no holes, no duplicates)"


def test_map_round_trip(tmp_path):
    tmap = TerrainMap(Grid(1.0, 5, 3), 3, ("uncertainty", "novelty"))
    tmap.fuse(
        Observation(
            CellRect(1, 0, 4, 2),
            np.full((3, 2, 3), 0.6, np.float32),
            {"uncertainty": np.ones((2, 3)), "novelty": np.full((2, 3), 0.3)},
            True,
        )
    )
    tmap.save(tmp_path / "maps", "float32")
    back = TerrainMap.load(tmp_path / "maps")
    np.testing.assert_array_equal(back.logodds, tmap.logodds)
    np.testing.assert_array_equal(back.train_counts, tmap.train_counts)
    np.testing.assert_array_equal(back.means["novelty"], tmap.means["novelty"])


def test_summed_area_table_matches_direct_sums():
    rng = np.random.default_rng(3)
    layer = rng.random((40, 50)).astype(np.float32)
    sat = SummedArea(layer)
    for _ in range(50):
        x0, x1 = sorted(rng.integers(0, 51, 2))
        y0, y1 = sorted(rng.integers(0, 41, 2))
        assert sat.sum(CellRect(x0, y0, x1, y1)) == pytest.approx(float(layer[y0:y1, x0:x1].sum()), rel=1e-6, abs=1e-6)
    xs0 = np.array([0, 10])
    ys0 = np.array([0, 5])
    xs1 = np.array([50, 20])
    ys1 = np.array([40, 25])
    np.testing.assert_allclose(sat.sums(xs0, ys0, xs1, ys1), [layer.sum(), layer[5:25, 10:20].sum()], rtol=1e-6)


def test_summed_area_fractional_rectangles_are_exact_for_piecewise_constant_layers():
    """Fractional corners interpolate the table: exact when the layer is constant within each cell."""
    rng = np.random.default_rng(4)
    layer = rng.random((12, 9))
    fine = np.kron(layer, np.ones((10, 10)))  # each cell split into 10 x 10 sub-cells
    sat = SummedArea(layer)
    x0, x1 = np.sort(rng.integers(0, 91, (2, 30)), axis=0)
    y0, y1 = np.sort(rng.integers(0, 121, (2, 30)), axis=0)
    direct = [fine[a:b, c:d].sum() / 100 for a, b, c, d in zip(y0, y1, x0, x1, strict=True)]
    np.testing.assert_allclose(sat.area_sums(x0 / 10, y0 / 10, x1 / 10, y1 / 10), direct, rtol=1e-9, atol=1e-9)
    for i in range(5):
        scalar = sat.area_sum(x0[i] / 10, y0[i] / 10, x1[i] / 10, y1[i] / 10)
        assert scalar == pytest.approx(direct[i], rel=1e-9, abs=1e-9)
    # Corners outside the layer are clipped to it.
    assert sat.area_sum(-3.0, -1.0, 20.0, 30.0) == pytest.approx(layer.sum())
