"""The unobserved prior: fixed, or a quantile of the observed cells' acquisition means (cached per tile)."""

import numpy as np
import pytest

from ippal.mapping.grid import CellRect, Grid
from ippal.mapping.prior import UnobservedPrior
from ippal.mapping.terrain import Observation, TerrainMap


def fuse(tmap: TerrainMap, rect: CellRect, score: float | np.ndarray, training: bool = True) -> None:
    scores = np.broadcast_to(np.float32(score), (rect.height, rect.width)).copy()
    probs = np.full((tmap.num_classes, rect.height, rect.width), 1.0 / tmap.num_classes, np.float32)
    tmap.fuse(Observation(rect, probs, {"uncertainty": scores}, training))


def brute_force(tmap: TerrainMap, q: float) -> float:
    return float(np.quantile(tmap.means["uncertainty"][tmap.hits > 0], q))


def test_quantile_of_a_toy_map_in_closed_form():
    """Four observed cells holding 1, 2, 3, 4 in different tiles: linear interpolation between order
    statistics, q(0.5) = 2.5, q(0.9) = 3 + 0.7 = 3.7, q(1) = 4; unobserved cells (0 in the means) never count."""
    tmap = TerrainMap(Grid(1.0, 6, 6), 2)
    for value, (x, y) in zip((4.0, 1.0, 3.0, 2.0), ((0, 0), (5, 0), (0, 5), (5, 5)), strict=True):
        fuse(tmap, CellRect(x, y, x + 1, y + 1), value)
    for q, expected in ((0.5, 2.5), (0.9, 3.7), (1.0, 4.0), (0.25, 1.75)):
        assert UnobservedPrior(0.1, q, tile=2).value(tmap, "uncertainty") == pytest.approx(expected, rel=1e-6)
    # A cell fused twice holds its running mean: (4 + 0) / 2 = 2, so the values are 1, 2, 2, 3.
    prior = UnobservedPrior(0.1, 1.0, tile=2)
    assert prior.value(tmap, "uncertainty") == pytest.approx(4.0)
    fuse(tmap, CellRect(0, 0, 1, 1), 0.0)
    assert prior.value(tmap, "uncertainty") == pytest.approx(3.0)  # the cached tile was refreshed
    assert UnobservedPrior(0.1, 0.5).value(tmap, "uncertainty") == pytest.approx(2.0)


def test_negative_scores_are_ordered_too():
    """The order statistics bisect over float32 bit patterns: negative values must keep their order."""
    tmap = TerrainMap(Grid(1.0, 4, 1), 2)
    for x, value in enumerate((3.0, -0.5, -2.0, 0.0)):
        fuse(tmap, CellRect(x, 0, x + 1, 1), value)
    assert UnobservedPrior(0.1, 0.25).value(tmap, "uncertainty") == pytest.approx(-2 + 0.75 * 1.5)
    assert UnobservedPrior(0.1, 0.5).value(tmap, "uncertainty") == pytest.approx(-0.25)
    assert UnobservedPrior(0.1, 1.0).value(tmap, "uncertainty") == pytest.approx(3.0)


def test_fallback_while_nothing_is_observed_and_without_a_quantile():
    tmap = TerrainMap(Grid(1.0, 8, 8), 2)
    relative, fixed = UnobservedPrior(0.1, 0.9), UnobservedPrior(0.1, None)
    assert relative.value(tmap, "uncertainty") == 0.1 and fixed.value(tmap, "uncertainty") == 0.1
    fuse(tmap, CellRect(2, 2, 4, 4), 0.006)
    assert relative.value(tmap, "uncertainty") == pytest.approx(0.006)
    assert fixed.value(tmap, "uncertainty") == 0.1
    with pytest.raises(ValueError, match=r"quantile must lie in \(0, 1\]"):
        UnobservedPrior(0.1, 0.0)


@pytest.mark.parametrize(
    ("rebuild", "chunks"),
    [(0.0, 16), (0.25, 3), (100.0, 1000)],
    ids=["rebuild-always", "rebuild-often", "rebuild-never"],
)
@pytest.mark.parametrize("levels", [None, 3], ids=["continuous", "many-equal-values"])
def test_cached_quantile_matches_a_full_recomputation_after_every_fusion(levels, rebuild, chunks):
    """Random overlapping rectangles on a grid that is no multiple of the tile side, one or several
    fused between decisions; with ``levels`` the scores take 3 values, so the sorted cache holds many
    equal values (each removal must take out exactly one copy)."""
    rng = np.random.default_rng(0)
    tmap = TerrainMap(Grid(1.0, 37, 23), 3)
    prior = UnobservedPrior(0.5, 0.9, tile=8, rebuild_fraction=rebuild, max_chunks=chunks)
    median = UnobservedPrior(0.5, 0.5, tile=8, rebuild_fraction=rebuild, max_chunks=chunks)
    for _ in range(30):
        for _ in range(int(rng.integers(1, 3))):
            x0, y0 = int(rng.integers(0, 35)), int(rng.integers(0, 21))
            rect = CellRect(x0, y0, min(37, x0 + int(rng.integers(1, 12))), min(23, y0 + int(rng.integers(1, 12))))
            scores = rng.random((rect.height, rect.width))
            if levels:
                scores = np.floor(scores * levels) / levels
            fuse(tmap, rect, scores.astype(np.float32), training=bool(rng.integers(2)))
        assert prior.value(tmap, "uncertainty") == pytest.approx(brute_force(tmap, 0.9), rel=1e-6)
        assert median.value(tmap, "uncertainty") == pytest.approx(brute_force(tmap, 0.5), rel=1e-6, abs=1e-7)
        cache = prior._cache
        observed = np.sort(tmap.means["uncertainty"][tmap.hits > 0])
        assert cache.size == observed.size
        assert [cache.kth(k) for k in (0, observed.size // 3, observed.size - 1)] == [
            observed[0],
            observed[observed.size // 3],
            observed[-1],
        ]
    np.testing.assert_array_equal(prior._cache.sorted_values(), observed)  # the whole multiset, in order
    # A map loaded from disk has observed cells but no update log: the first call scans every tile.
    loaded = TerrainMap(tmap.grid, 3)
    loaded.hits, loaded.means = tmap.hits.copy(), {k: v.copy() for k, v in tmap.means.items()}
    assert not loaded.updates
    assert UnobservedPrior(0.5, 0.9, tile=8).value(loaded, "uncertainty") == pytest.approx(brute_force(tmap, 0.9))
    # Another map (a new mission) is not answered from the cache of the first.
    other = TerrainMap(tmap.grid, 3)
    fuse(other, CellRect(0, 0, 2, 2), 7.0)
    assert prior.value(other, "uncertainty") == pytest.approx(7.0)
