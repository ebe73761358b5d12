"""Annotators: each one's budget and choice on toy images, and the oracle's answers to requests."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ippal.core.errors import ConfigError
from ippal.labelling.annotators import (
    PAPER_FRACTION,
    DenseAnnotator,
    ImpurityPixels,
    RandomPixels,
    Request,
    Superpixels,
    UncertainPixels,
    pooled_top,
    region_impurity,
)
from ippal.labelling.oracle import answer
from ippal.mission.predictions import ImagePrediction, predictive_entropy

H = W = 64


def _prediction(classes: np.ndarray, entropy: np.ndarray, num_classes: int = 6) -> ImagePrediction:
    return ImagePrediction(
        classes.astype(np.uint8), entropy.astype(np.float32), -entropy.astype(np.float32), num_classes
    )


def _image(seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (H, W, 3), dtype=np.uint8)


def test_the_paper_budget_is_0_625_percent_of_the_pixels():
    assert pytest.approx(0.00625) == PAPER_FRACTION
    assert RandomPixels().budget((H, W)) == round(0.00625 * H * W) == 26
    assert RandomPixels().budget((4, 4)) == 1  # never zero
    assert RandomPixels(pixels=10).budget((H, W)) == 10
    assert RandomPixels(pixels=10**6).budget((H, W)) == H * W


def test_dense_requests_every_pixel_with_no_clicks():
    request = DenseAnnotator().request(_image(), None, np.random.default_rng(0))
    assert request.pixels == H * W and request.clicks is None and request.mask.all()


def test_random_pixels_are_the_budget_distinct_and_fixed_by_the_generator():
    annotator = RandomPixels()
    a = annotator.request(_image(), None, np.random.default_rng(1))
    b = annotator.request(_image(), None, np.random.default_rng(1))
    c = annotator.request(_image(), None, np.random.default_rng(2))
    assert a.pixels == a.clicks == 26
    np.testing.assert_array_equal(a.mask, b.mask)
    assert not np.array_equal(a.mask, c.mask)
    rows = np.nonzero(a.mask)[0]
    assert len(set(rows.tolist())) > 5  # spread over the image, not one run of rows


def test_uncertain_pixels_top_k_and_pool():
    entropy = np.random.default_rng(3).permutation(H * W).reshape(H, W).astype(np.float32)  # distinct values
    prediction = _prediction(np.zeros((H, W)), entropy)
    top = UncertainPixels(pool_fraction=0.0).request(_image(), prediction, np.random.default_rng(0))
    np.testing.assert_array_equal(np.sort(entropy[top.mask]), np.arange(H * W - 26, H * W, dtype=np.float32))
    pooled = UncertainPixels(pool_fraction=0.05).request(_image(), prediction, np.random.default_rng(0))
    pool = math.ceil(0.05 * H * W)
    assert pooled.pixels == 26 and (entropy[pooled.mask] >= H * W - pool).all()
    assert not np.array_equal(pooled.mask, top.mask)
    # score: acquisition ranks by the mission's score (here the negated entropy: the least entropic pixels)
    by_score = UncertainPixels(score="acquisition", pool_fraction=0.0).request(
        _image(), prediction, np.random.default_rng(0)
    )
    np.testing.assert_array_equal(np.sort(entropy[by_score.mask]), np.arange(26, dtype=np.float32))


def test_ties_are_broken_at_random_not_by_pixel_order():
    flat = np.zeros(H * W, np.float32)
    picks = [pooled_top(flat.reshape(H, W), 26, 0.0, np.random.default_rng(s)) for s in range(2)]
    assert not np.array_equal(np.sort(picks[0]), np.sort(picks[1]))
    assert picks[0].max() > 26  # not the first 26 pixels


def test_region_impurity_closed_form_on_a_two_class_image():
    classes = np.zeros((8, 8), np.uint8)
    classes[:, 4:] = 1
    impurity = region_impurity(classes, 2, 3)
    boundary = -(2 / 3 * math.log(2 / 3) + 1 / 3 * math.log(1 / 3))
    np.testing.assert_allclose(impurity[1:-1, 3], boundary, rtol=1e-5)  # 6 of class 0, 3 of class 1
    np.testing.assert_allclose(impurity[1:-1, 4], boundary, rtol=1e-5)
    assert (impurity[:, :3] == 0).all() and (impurity[:, 5:] == 0).all()
    # at the border the window is clipped to the image: 4 of class 0, 2 of class 1 -> the same fractions
    assert impurity[0, 3] == pytest.approx(boundary, rel=1e-5)


def test_impurity_pixels_lie_on_predicted_boundaries():
    classes = np.zeros((H, W), np.uint8)
    classes[:, 32:] = 1
    classes[40:, :] = 2
    prediction = _prediction(classes, np.zeros((H, W)))
    request = ImpurityPixels(pool_fraction=0.0).request(_image(), prediction, np.random.default_rng(0))
    assert request.pixels == 26
    impurity = region_impurity(classes, 6, 3)
    assert (impurity[request.mask] > 0).all()
    weighted = ImpurityPixels(with_uncertainty=True, pool_fraction=0.0)
    entropy = np.zeros((H, W), np.float32)
    entropy[:20] = 1.0  # uncertainty only in the top rows: the chosen boundary pixels move there
    chosen = weighted.request(_image(), _prediction(classes, entropy), np.random.default_rng(0)).mask
    assert (np.nonzero(chosen)[0] < 21).all()


def test_superpixels_take_whole_regions_of_the_uncertain_quadrant_within_the_budget():
    image = np.zeros((H, W, 3), np.uint8)
    image[:32, :32] = (200, 30, 30)
    image[:32, 32:] = (30, 200, 30)
    image[32:, :32] = (30, 30, 200)
    image[32:, 32:] = (200, 200, 30)
    entropy = np.zeros((H, W), np.float32)
    entropy[32:, 32:] = 1.0
    annotator = Superpixels(pixels=64, region_px=16)
    request = annotator.request(image, _prediction(np.zeros((H, W)), entropy), np.random.default_rng(0))
    regions = annotator.segments(image)
    chosen = np.unique(regions[request.mask])
    assert request.pixels <= 64 and request.clicks == len(chosen) >= 1
    np.testing.assert_array_equal(request.mask, np.isin(regions, chosen))  # whole regions only
    assert (entropy[request.mask] == 1.0).all()


def test_answer_points_and_region_majorities():
    truth = np.array([[0, 1, 1], [2, 2, 255]], np.uint8)
    points = Request(np.array([[True, False, True], [False, False, True]]))
    np.testing.assert_array_equal(answer(truth, points, 255), [[0, 255, 1], [255, 255, 255]])
    regions = np.array([[0, 0, 0], [1, 1, 2]], np.int32)
    request = Request(np.ones((2, 3), bool), regions)
    # region 0: labels 0, 1, 1 -> 1; region 1: 2, 2 -> 2; region 2: only ignore -> ignore
    np.testing.assert_array_equal(answer(truth, request, 255), [[1, 1, 1], [2, 2, 255]])
    assert request.clicks == 3
    tie = Request(np.ones((1, 2), bool), np.zeros((1, 2), np.int32))
    np.testing.assert_array_equal(answer(np.array([[3, 1]], np.uint8), tie, 255), [[1, 1]])  # lower class


def test_bad_annotator_settings_name_the_key():
    with pytest.raises(ConfigError, match="annotator.fraction"):
        RandomPixels(fraction=0.0)
    with pytest.raises(ConfigError, match="annotator.kernel_size"):
        ImpurityPixels(kernel_size=4)
    with pytest.raises(ConfigError, match="annotator.score"):
        UncertainPixels(score="bald")
    with pytest.raises(ValueError, match="needs the mission's predictions"):
        UncertainPixels().request(_image(), None, np.random.default_rng(0))


def test_predictive_entropy_closed_form():
    probs = np.zeros((4, 2, 2), np.float32)
    probs[:, 0, 0] = 0.25
    probs[0, 0, 1] = probs[0, 1, 0] = probs[0, 1, 1] = 1.0
    entropy = predictive_entropy(probs)
    assert entropy[0, 0] == pytest.approx(math.log(4), rel=1e-6)
    assert entropy[1, 1] == pytest.approx(0.0, abs=1e-6)
