"""Pseudo labels: projection of map cells to image pixels, class-balanced selection, accuracy on a toy world."""

from __future__ import annotations

import numpy as np
import pytest

from ippal.core.imageset import ImageSet
from ippal.labelling.pseudo import (
    PseudoLabelConfig,
    balanced_quotas,
    pixel_cells,
    project_map,
    pseudo_labels,
    score_threshold,
    select,
)
from ippal.mapping.grid import Grid
from ippal.mapping.terrain import Observation, TerrainMap

K = 3
CELL_M = 1.0
FOOTPRINT = (8.0, 8.0)  # metres: 8 x 8 cells under a 16 x 16 px image
IMAGE = (16, 16)


def _toy_world(rng: np.random.Generator) -> np.ndarray:
    """(40, 40) cells of 4 x 4 blocks of classes 0..K-1 (one class per block, class 2 rare)."""
    blocks = rng.choice(K, size=(10, 10), p=[0.6, 0.3, 0.1])
    return np.kron(blocks, np.ones((4, 4), np.int64)).astype(np.uint8)


def _image_truth(world: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """The world's labels under a 16 x 16 px image at ``pose`` (2 px per cell)."""
    rows, cols = pixel_cells(pose, FOOTPRINT, IMAGE, CELL_M, world.shape)
    return world[rows[:, None], cols[None, :]]


def _fuse(tmap: TerrainMap, world: np.ndarray, pose: np.ndarray, confidence: float, score: float) -> None:
    truth = _image_truth(world, pose)
    probs = np.full((K, *IMAGE), (1 - confidence) / (K - 1), np.float32)
    np.put_along_axis(probs, truth[None].astype(np.int64), confidence, axis=0)
    rect = tmap.grid.footprint(pose[0], pose[1], FOOTPRINT)
    tmap.fuse(Observation(rect, probs, {"uncertainty": np.full(IMAGE, score, np.float32)}, training=True))


POSES = np.array([[8.0, 8.0, 10.0], [16.0, 12.0, 10.0], [28.0, 20.0, 10.0], [20.0, 32.0, 10.0]])


def test_pixel_centres_fall_in_the_cells_of_the_footprint():
    rows, cols = pixel_cells(np.array([8.0, 8.0, 10.0]), FOOTPRINT, IMAGE, CELL_M, (40, 40))
    # x from 4 to 12 m: pixel c (0.5 m wide) has its centre at 4.25 + 0.5 c -> cell floor of that
    np.testing.assert_array_equal(cols, np.floor(4.25 + 0.5 * np.arange(16)).astype(int))
    np.testing.assert_array_equal(rows, cols)
    edge_rows, _ = pixel_cells(np.array([1.0, 1.0, 10.0]), FOOTPRINT, IMAGE, CELL_M, (40, 40))
    assert edge_rows.min() == 0  # clipped to the grid


def test_projection_returns_what_was_fused_at_the_same_pose():
    rng = np.random.default_rng(0)
    world = _toy_world(rng)
    tmap = TerrainMap(Grid(CELL_M, 40, 40), K)
    for pose in POSES:
        _fuse(tmap, world, pose, 0.9, 0.2)
    view = project_map(tmap, "uncertainty", POSES, FOOTPRINT, IMAGE)
    for i, pose in enumerate(POSES):
        np.testing.assert_array_equal(view.probs[i].argmax(axis=0), _image_truth(world, pose))
    assert view.observed.all()
    np.testing.assert_allclose(view.probs.sum(axis=1), 1.0, rtol=1e-5)
    np.testing.assert_allclose(view.scores, 0.2, rtol=1e-6)
    unseen = project_map(tmap, "uncertainty", np.array([[36.0, 4.0, 10.0]]), FOOTPRINT, IMAGE)
    assert not unseen.observed[0].all()


def test_balanced_quotas_water_filling():
    np.testing.assert_array_equal(balanced_quotas(np.array([1, 1, 10]), 12), [1, 1, 10])
    np.testing.assert_array_equal(balanced_quotas(np.array([5, 100, 100]), 30), [5, 13, 12])
    np.testing.assert_array_equal(balanced_quotas(np.array([0, 50, 7]), 20), [0, 13, 7])
    np.testing.assert_array_equal(balanced_quotas(np.array([3, 4]), 100), [3, 4])  # all there is


def test_class_balanced_selection_lifts_the_rare_class():
    labels = np.zeros((1, 10, 100), np.uint8)
    labels[0, :, :10] = 1  # class 1: 100 pixels, class 0: 900
    allowed = np.ones_like(labels, bool)
    chosen = select(labels, allowed, 100, True, np.random.default_rng(0), 2)
    assert chosen.sum() == 100 and (labels[chosen] == 1).sum() == 50
    uniform = select(labels, allowed, 100, False, np.random.default_rng(0), 2)
    assert uniform.sum() == 100 and (labels[uniform] == 1).sum() < 25


def test_pseudo_labels_on_a_toy_world_are_correct_confident_and_apart_from_human_labels():
    rng = np.random.default_rng(1)
    world = _toy_world(rng)
    tmap = TerrainMap(Grid(CELL_M, 40, 40), K)
    for pose in POSES:
        _fuse(tmap, world, pose, 0.95, 0.1)
    wrong_pose = np.array([32.0, 32.0, 10.0])  # a confidently wrong image elsewhere, with a high score
    wrong = (_image_truth(world, wrong_pose) + 1) % K
    probs = np.full((K, *IMAGE), 0.05 / (K - 1), np.float32)
    np.put_along_axis(probs, wrong[None].astype(np.int64), 0.95, axis=0)
    rect = tmap.grid.footprint(*wrong_pose[:2], FOOTPRINT)
    tmap.fuse(Observation(rect, probs, {"uncertainty": np.full(IMAGE, 0.9, np.float32)}, training=True))
    poses = np.vstack([POSES, wrong_pose])
    truth = np.stack([_image_truth(world, p) for p in poses])
    view = project_map(tmap, "uncertainty", poses, FOOTPRINT, IMAGE)
    human = np.zeros(truth.shape, bool)
    human[:, ::4, ::4] = True
    cfg = PseudoLabelConfig(enabled=True, min_probability=0.9, max_score_quantile=0.5, fraction=None)
    threshold = score_threshold(tmap, "uncertainty", 0.5)
    assert threshold == pytest.approx(0.1)  # most observed cells carry 0.1; the wrong image's own carry 0.9
    pseudo = pseudo_labels(view, human, cfg, threshold, 255, np.random.default_rng(0))
    has = pseudo != 255
    assert has.any() and not (has & human).any()
    # everything chosen is correct: the wrong image's cells fail the score test
    np.testing.assert_array_equal(pseudo[has], truth[has])
    assert not has[-1][truth[-1] != _image_truth(world, wrong_pose)].any()
    assert not has[-1][(view.scores[-1] > threshold)].any()
    # with no score test the confidently wrong cells get through: accuracy against the oracle drops
    loose = pseudo_labels(
        view,
        human,
        PseudoLabelConfig(enabled=True, max_score_quantile=None, fraction=None),
        np.inf,
        255,
        np.random.default_rng(0),
    )
    assert (loose[-1] != 255).any() and (loose[loose != 255] != truth[loose != 255]).any()
    # a budget: fraction of the pixels, class-balanced, a subset of the unbudgeted candidates
    budgeted = pseudo_labels(
        view, human, PseudoLabelConfig(enabled=True, fraction=0.05), threshold, 255, np.random.default_rng(0)
    )
    assert (budgeted != 255).sum() == round(0.05 * truth.size)
    assert ((budgeted != 255) <= has).all()


def test_image_sets_keep_pseudo_labels_apart_and_fill_the_ignore_index(tmp_path):
    images = np.zeros((2, 4, 4, 3), np.uint8)
    labels = np.full((2, 4, 4), 255, np.uint8)
    plain = ImageSet(images, labels, meta={"classes": {"ignore_index": 255}})
    pseudo = np.full((2, 4, 4), 255, np.uint8)
    pseudo[1, 0, 0] = 2
    with_pseudo = ImageSet(images, labels.copy(), pseudo_labels=pseudo)
    both = plain.concatenate(with_pseudo)
    assert both.pseudo_labels is not None and both.pseudo_labels.shape == (4, 4, 4)
    assert (both.pseudo_labels[:2] == 255).all() and both.pseudo_labels[3, 0, 0] == 2
    both.save(tmp_path / "set")
    again = ImageSet.load(tmp_path / "set")
    np.testing.assert_array_equal(again.pseudo_labels, both.pseudo_labels)
    np.testing.assert_array_equal(again.subset([3]).pseudo_labels, pseudo[1:])
    assert ImageSet.load(tmp_path / "set").labels is not None
    plain.save(tmp_path / "plain")
    assert ImageSet.load(tmp_path / "plain").pseudo_labels is None
