"""The map-calibration benchmark's measures (benchmarks/map_calibration.py): ECE, fusion rules, look-ups."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from ippal.mapping.grid import Grid
from tests.conftest import PROJECT_ROOT

_spec = importlib.util.spec_from_file_location("map_calibration", PROJECT_ROOT / "benchmarks" / "map_calibration.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def test_calibration_of_a_known_set() -> None:
    # Four pixels at 0.95 (three right) and four at 0.55 (two right): accuracy 5/8; ECE over the two
    # occupied bins |0.95 - 0.75| / 2 + |0.55 - 0.5| / 2 = 0.125.
    confidence = np.array([0.95] * 4 + [0.55] * 4)
    correct = np.array([1, 1, 1, 0, 1, 1, 0, 0], bool)
    out = bench.calibration(confidence, correct)
    assert out["pixels"] == 8
    assert out["accuracy"] == pytest.approx(5 / 8)
    assert out["confidence"] == pytest.approx(0.75)
    assert out["ece"] == pytest.approx(0.125)
    assert out["confident_share"] == pytest.approx(0.5)
    assert out["confident_accuracy"] == pytest.approx(0.75)
    assert out["confident_confidence"] == pytest.approx(0.95)


def test_a_perfectly_calibrated_set_has_no_ece_and_empty_sets_are_marked() -> None:
    confidence = np.full(10, 0.7)
    correct = np.arange(10) < 7
    assert bench.calibration(confidence, correct)["ece"] == pytest.approx(0.0, abs=1e-12)
    assert bench.calibration(np.array([]), np.array([], bool)) == {"pixels": 0}
    assert bench.calibration(np.array([0.6]), np.array([True]))["confident_accuracy"] is None


def test_two_identical_views_sum_their_evidence_and_the_means_do_not() -> None:
    """Fused twice, a 0.7 prediction of 3 classes gains twice the log-odds; both means keep one view's."""
    grid = Grid.for_world((4.0, 4.0), 1.0)
    p = np.array([0.7, 0.2, 0.1], np.float32)
    probs = np.broadcast_to(p[None, :, None, None], (2, 3, 4, 4)).copy()
    poses = np.array([[2.0, 2.0, 10.0], [2.0, 2.0, 10.0]])
    summed, mean_logodds, mean_probs, hits = bench.fused_collected(probs, poses, grid, (4.0, 4.0))
    l0 = math.log(1 / 3) - math.log(2 / 3)
    logit = np.log(p) - np.log1p(-p)
    np.testing.assert_allclose(summed[:, 1, 1], l0 + 2 * (logit - l0), rtol=1e-5)
    np.testing.assert_allclose(mean_logodds[:, 1, 1], logit, rtol=1e-5)
    np.testing.assert_allclose(mean_probs[:, 1, 1], p, rtol=1e-6)
    assert hits.max() == 2 and hits.min() == 2
    one = bench.normalised(mean_logodds)[:, 1, 1]
    two = bench.normalised(summed)[:, 1, 1]
    assert two[0] > one[0] > 0.5  # the same evidence twice: more confident


def test_under_pixels_looks_up_the_cell_under_each_pixel_centre() -> None:
    layer = np.arange(16, dtype=np.float32).reshape(4, 4)  # cell (row, col) holds 4 * row + col
    poses = np.array([[1.0, 1.0, 10.0], [3.0, 1.0, 10.0]])  # 2 m footprints: cells 0-1, then columns 2-3
    out = bench.under_pixels(layer, poses, (2.0, 2.0), (4, 4), 1.0)
    assert out.shape == (2, 4, 4)
    np.testing.assert_array_equal(out[0, :, 0], [0, 0, 4, 4])  # rows along +y, two pixels per cell
    np.testing.assert_array_equal(out[1, 0], [2, 2, 3, 3])
    stacked = bench.under_pixels(np.stack([layer, -layer]), poses, (2.0, 2.0), (4, 4), 1.0)
    assert stacked.shape == (2, 2, 4, 4)
    np.testing.assert_array_equal(stacked[:, 1], -out)


def _two_image_map():
    """An 8 x 8 m map of 1 m cells and two 4 x 4 px images on it (one pixel per cell): the left image's
    cells say class 0 at 0.99 with score 0.1, the right image's class 0 at 0.6 with score 0.5."""
    from ippal.mapping.terrain import Observation, TerrainMap

    grid = Grid.for_world((8.0, 8.0), 1.0)
    tmap = TerrainMap(grid, 2, ("uncertainty",))
    poses = np.array([[2.0, 4.0, 10.0], [6.0, 4.0, 10.0]])
    for pose, p0, score in zip(poses, (0.99, 0.6), (0.1, 0.5), strict=True):
        probs = np.stack([np.full((4, 4), p0), np.full((4, 4), 1 - p0)]).astype(np.float32)
        rect = grid.footprint(pose[0], pose[1], (4.0, 4.0))
        tmap.fuse(Observation(rect, probs, {"uncertainty": np.full((4, 4), score, np.float32)}, training=True))
    truth = np.zeros((2, 4, 4), np.uint8)
    truth[0, :, 2:] = 1  # the confident cells are right in columns 0-1 only
    labels = np.full((2, 4, 4), 255, np.uint8)
    labels[0, 0] = truth[0, 0]  # a human labelled the left image's first row
    return tmap, poses, truth, labels


def test_pseudo_rows_count_the_confident_unlabelled_pixels_the_label_stage_may_use() -> None:
    from ippal.labelling.pseudo import PseudoLabelConfig, project_map, pseudo_labels, score_threshold

    tmap, poses, truth, labels = _two_image_map()
    valid = np.ones(truth.shape, bool)
    cfg = PseudoLabelConfig(enabled=True, max_score_quantile=0.5, fraction=None)
    out = bench.pseudo_rows(tmap, poses, (4.0, 4.0), cfg, labels, None, 255, truth, valid)
    candidates = out["map, candidates"]
    # The right image is not confident (0.6 < 0.9); of the left image's 16 pixels, row 0 is human.
    assert candidates["pixels"] == 12
    assert candidates["accuracy"] == pytest.approx(0.5)
    assert candidates["confidence"] == pytest.approx(0.99, abs=1e-3)
    assert "map, pseudo labels" not in out

    view = project_map(tmap, "uncertainty", poses, (4.0, 4.0), (4, 4))
    threshold = score_threshold(tmap, "uncertainty", cfg.max_score_quantile)
    drawn = PseudoLabelConfig(enabled=True, max_score_quantile=0.5, fraction=3 / 32, class_balanced=False)
    pseudo = pseudo_labels(view, labels != 255, drawn, threshold, 255, np.random.default_rng(0))
    assert (pseudo != 255).sum() == 3
    chosen = bench.pseudo_rows(tmap, poses, (4.0, 4.0), cfg, labels, pseudo, 255, truth, valid)["map, pseudo labels"]
    assert chosen["pixels"] == 3
    assert chosen["accuracy"] == pytest.approx(((pseudo == truth) & (pseudo != 255)).sum() / 3)
    tight = PseudoLabelConfig(enabled=True, max_score_quantile=0.1, fraction=None)
    tight_rows = bench.pseudo_rows(tmap, poses, (4.0, 4.0), tight, labels, None, 255, truth, valid)
    assert tight_rows["map, candidates"]["pixels"] == 12  # the 0.1 quantile of the scores is the left image's own


def test_pseudo_rows_of_a_run_read_the_missions_images_at_the_end_of_its_labelled_set(tmp_path) -> None:
    from omegaconf import OmegaConf

    from ippal.core.imageset import ImageSet
    from ippal.pipeline.layout import Layout

    tmap, poses, truth, labels = _two_image_map()
    earlier = np.zeros((1, 4, 4), np.uint8)  # an earlier mission's image, labelled everywhere
    images = np.zeros((3, 4, 4, 3), np.uint8)
    records = [{"pose": [1.0, 1.0, 10.0]}] + [{"pose": list(p)} for p in poses]
    labelled = ImageSet(images, np.concatenate([earlier, labels]), records, {"classes": {"ignore_index": 255}})
    layout = Layout(tmp_path)
    labelled.save(layout.labelled(3))
    collected = ImageSet(images[1:], None, records[1:])
    params = OmegaConf.create({"labelling": {"pseudo_labels": {"enabled": True, "max_score_quantile": 0.5}}})
    rows = bench._pseudo_rows(params, layout, 3, tmap, collected, (4.0, 4.0), truth, np.ones(truth.shape, bool))
    assert rows["map, candidates"]["pixels"] == 12  # the first image's labels would have left none
