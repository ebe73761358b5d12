import numpy as np
import pytest

from ippal.core.errors import ConfigError
from ippal.mapping.grid import CellRect, Grid, MappingConfig
from ippal.mapping.sums import SummedArea
from ippal.mapping.terrain import (
    PROB_CLIP,
    Observation,
    TerrainMap,
    compact_counts,
    increment_counts,
    logit,
    resample_to_cells,
)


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


class DenseReference:
    """The fusion rules on dense arrays, as the map computed them before tiling (log-odds of ``dtype``)."""

    def __init__(self, grid, num_classes, names, dtype):
        self.prior = float(logit(1.0 / num_classes))
        self.logodds = np.full((num_classes, *grid.shape), self.prior, dtype)
        self.abs_deltas = np.zeros(grid.shape)  # largest |increment| per cell, for error bounds
        self.means = {name: np.zeros(grid.shape, np.float32) for name in names}
        self.hits = np.zeros(grid.shape, np.int64)
        self.train_counts = np.zeros(grid.shape, np.int64)

    def fuse(self, obs):
        rows, cols = obs.rect.slices
        probs = np.clip(np.stack([resample_to_cells(v, obs.rect) for v in obs.probs]), PROB_CLIP, 1.0 - PROB_CLIP)
        if self.logodds.dtype == np.float64:
            probs = probs.astype(np.float64)
        delta = logit(probs) - self.prior
        self.logodds[:, rows, cols] += delta
        self.abs_deltas[rows, cols] = np.maximum(self.abs_deltas[rows, cols], np.abs(delta).max(axis=0))
        self.hits[rows, cols] += 1
        hits = self.hits[rows, cols].astype(np.float32)
        for name, values in obs.scores.items():
            mean = self.means[name][rows, cols]
            mean += (resample_to_cells(values, obs.rect) - mean) / hits
        if obs.training:
            self.train_counts[rows, cols] += 1


def fusion_sequence(rng, grid, num_classes, n):
    """Observations at random rectangles (some at the grid edge), at, above and below cell resolution."""
    for k in range(n):
        w, h = (int(v) for v in rng.integers(3, 40, 2))
        x0, y0 = int(rng.integers(0, grid.width - w + 1)), int(rng.integers(0, grid.height - h + 1))
        if k % 7 == 0:
            x0 = grid.width - w
        scale = (1.0, 2.0, 0.5)[k % 3]  # image pixels per cell: 1:1, area-averaged, bilinear
        ph, pw = max(1, round(h * scale)), max(1, round(w * scale))
        probs = rng.dirichlet(np.full(num_classes, 0.3), (ph, pw)).transpose(2, 0, 1).astype(np.float32)
        scores = {"uncertainty": rng.random((ph, pw)), "novelty": rng.random((ph, pw)).astype(np.float32)}
        yield Observation(CellRect(x0, y0, x0 + w, y0 + h), probs, scores, training=bool(rng.random() < 0.6))


def test_tiled_map_equals_the_dense_float32_map_bit_for_bit():
    """Tiles and in-place operations change where values live, not one bit of them (missions fly alike)."""
    rng = np.random.default_rng(5)
    grid = Grid(1.0, 200, 110)
    names = ("uncertainty", "novelty")
    tmap, dense = TerrainMap(grid, 5, names, tile_cells=16), DenseReference(grid, 5, names, np.float32)
    for obs in fusion_sequence(rng, grid, 5, 60):
        tmap.fuse(obs)
        dense.fuse(obs)
    np.testing.assert_array_equal(np.asarray(tmap.logodds), dense.logodds)
    for name in names:
        np.testing.assert_array_equal(tmap.means[name], dense.means[name])
    np.testing.assert_array_equal(tmap.hits, dense.hits)
    np.testing.assert_array_equal(tmap.train_counts, dense.train_counts)
    np.testing.assert_array_equal(tmap.semantics(), np.argmax(dense.logodds, axis=0))
    np.testing.assert_array_equal(tmap.probabilities(), 1.0 / (1.0 + np.exp(-dense.logodds)))
    assert 0 < tmap.logodds.tiles_allocated < tmap.logodds.tiles_y * tmap.logodds.tiles_x, "some tiles never touched"


@pytest.mark.parametrize("dtype", ["float32", "float16"])
def test_log_odds_stay_within_the_rounding_bound_of_float64(dtype):
    """The prior is rounded once and each fused image rounds every touched log-odds once: after n images a
    cell is off from the float64 sum by at most (n + 1) * eps * max |l| along the way (eps = 2^-24 for
    float32, 2^-11 for float16), plus the float32 evaluation of logit (a few float32 ulps per increment)."""
    rng = np.random.default_rng(6)
    grid = Grid(1.0, 60, 50)
    tmap = TerrainMap(grid, 4, ("uncertainty", "novelty"), logodds_dtype=dtype, tile_cells=16)
    reference = DenseReference(grid, 4, ("uncertainty", "novelty"), np.float64)
    for obs in fusion_sequence(rng, grid, 4, 300):
        tmap.fuse(obs)
        reference.fuse(obs)
    n = reference.hits
    assert n.max() >= 40, "a long enough sequence"
    eps = {"float32": 2.0**-24, "float16": 2.0**-11}[dtype]
    largest = np.abs(reference.prior) + n * reference.abs_deltas  # bounds |l| at every step
    bound = (n + 1) * eps * largest + n * 1e-6 * reference.abs_deltas
    error = np.abs(np.asarray(tmap.logodds).astype(np.float64) - reference.logodds)
    assert np.all(error <= bound)
    if dtype == "float16":
        assert error.max() > 100 * 2.0**-24 * largest.max(), "float16 rounds more than float32 would"


def test_counts_are_compact_and_promoted_before_they_overflow():
    layer = np.zeros((4, 4), np.uint8)
    layer[1, 1] = 254
    layer = increment_counts(layer, CellRect(0, 0, 2, 2))
    assert layer.dtype == np.uint8 and layer[1, 1] == 255
    layer = increment_counts(layer, CellRect(1, 1, 3, 3))
    assert layer.dtype == np.uint16 and layer[1, 1] == 256 and layer[0, 0] == 1 and layer[2, 2] == 1
    layer[3, 3] = 65535
    layer = increment_counts(layer, CellRect(3, 3, 4, 4))
    assert layer.dtype == np.uint32 and layer[3, 3] == 65536 and layer[1, 1] == 256
    layer[0, 0] = np.iinfo(np.uint32).max
    with pytest.raises(OverflowError, match="counted 4294967295 times"):
        increment_counts(layer, CellRect(0, 0, 1, 1))
    assert compact_counts(np.array([[0, 254]], np.int32)).dtype == np.uint8
    assert compact_counts(np.array([[0, 255]], np.int32)).dtype == np.uint16
    with pytest.raises(ValueError, match="counts must be >= 0"):
        compact_counts(np.array([-1]))


def test_map_promotes_hits_and_training_counts_on_the_fly():
    grid = Grid(1.0, 4, 4)
    tmap = TerrainMap(grid, 2)
    tmap.hits[0, 0] = 255
    tmap.train_counts[0, 0] = 255
    probs = np.full((2, 4, 4), 0.5, np.float32)
    tmap.fuse(Observation(CellRect(0, 0, 4, 4), probs, {"uncertainty": np.ones((4, 4))}, training=True))
    assert tmap.hits.dtype == np.uint16 and tmap.hits[0, 0] == 256 and tmap.hits[3, 3] == 1
    assert tmap.train_counts.dtype == np.uint16 and tmap.train_counts[0, 0] == 256
    tmap.count_training(CellRect(0, 0, 1, 1))
    assert tmap.train_counts[0, 0] == 257
    assert tmap.means["uncertainty"][0, 0] == pytest.approx(1.0 / 256)  # mean over 256 hits, 255 earlier zeros


def test_map_memory_follows_the_observed_area():
    grid = Grid(0.15, 2000, 1000)
    tmap = TerrainMap(grid, 7, tile_cells=100)
    dense_logodds = 7 * 2000 * 1000 * 4
    assert tmap.nbytes()["logodds"] == 0
    rect = CellRect(300, 200, 700, 600)  # 400 x 400 cells on whole tiles: 16 of them
    tmap.fuse(Observation(rect, np.full((7, 400, 400), 1 / 7, np.float32), {"uncertainty": np.ones((400, 400))}, True))
    sizes = tmap.nbytes()
    assert sizes["logodds"] == 16 * 7 * 100 * 100 * 4 == dense_logodds * (400 * 400) // (2000 * 1000)
    assert sizes["hits"] == sizes["train_counts"] == 2000 * 1000  # one byte a cell
    assert sizes["means.uncertainty"] == 2000 * 1000 * 4


def test_loaded_map_reads_like_the_file_and_stays_sparse(tmp_path):
    grid = Grid(1.0, 600, 300)
    tmap = TerrainMap(grid, 3)  # default tiles of 128 cells (a loaded map has those too)
    probs = np.full((3, 40, 50), 0.6, np.float32)
    tmap.fuse(Observation(CellRect(100, 110, 150, 150), probs, {"uncertainty": np.ones((40, 50))}, True))
    tmap.save(tmp_path / "maps")  # log-odds as float16: the prior of unobserved cells is rounded too
    back = TerrainMap.load(tmp_path / "maps")
    stored = np.load(tmp_path / "maps" / "logodds.npy")
    assert stored.dtype == np.float16
    np.testing.assert_array_equal(np.asarray(back.logodds), stored.astype(np.float32))
    assert back.logodds.tiles_allocated == tmap.logodds.tiles_allocated == 4
    assert back.hits.dtype == np.uint8 and int(back.hits.sum()) == 40 * 50
    with pytest.raises(ValueError, match="logodds_dtype must be float32 or float16"):
        TerrainMap(grid, 3, logodds_dtype="float64")
    with pytest.raises(ConfigError, match="logodds_dtype"):
        MappingConfig(logodds_dtype="float64")
