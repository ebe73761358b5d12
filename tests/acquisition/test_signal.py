"""The AUROC of an acquisition score for misclassified pixels: closed forms, by hand, over batches, ECE."""

import math

import numpy as np
import pytest
import torch

from ippal.acquisition.signal import UncertaintySignal, auroc
from ippal.learning.metrics import SegmentationMetrics


def batch(scores, events, ignore=None, k=3):
    """probs/scores/target (1, 1, N) whose argmax (class 0) is wrong exactly where ``events`` is True."""
    events = np.asarray(events, bool)
    n = events.size
    probs = np.zeros((1, k, 1, n), np.float32)
    probs[0, 0] = 0.6
    probs[0, 1:] = 0.4 / (k - 1)
    target = np.where(events, 1, 0).astype(np.int64)
    if ignore is not None:
        target[np.asarray(ignore, bool)] = 255
    return probs, np.asarray(scores, np.float32).reshape(1, 1, n), target.reshape(1, 1, n)


def signal_of(scores, events, ignore=None):
    s = UncertaintySignal(3)
    s.update(*batch(scores, events, ignore))
    return s


@pytest.mark.parametrize("exact", [True, False], ids=["function", "accumulator"])
def test_closed_forms(exact):
    def value(scores, events):
        return auroc(np.asarray(scores), np.asarray(events)) if exact else signal_of(scores, events).auroc()

    events = [False, False, False, True, True]
    assert value([0.1, 0.2, 0.3, 0.4, 0.5], events) == 1.0  # every error above every correct pixel
    assert value([0.5, 0.4, 0.3, 0.2, 0.1], events) == 0.0  # reversed
    assert value([0.3] * 5, events) == 0.5  # all tied
    # Hand-computed: errors 0.35 and 0.8 against correct 0.1 and 0.4: 0.35 beats 0.1 only, 0.8 beats both.
    assert value([0.1, 0.4, 0.35, 0.8], [False, False, True, True]) == pytest.approx(3 / 4)
    # A tie counts one half: errors 2 and 3 against correct 1 and 2 -> (1 + 0.5 + 2) / 4.
    assert value([1.0, 2.0, 2.0, 3.0], [False, True, False, True]) == pytest.approx(3.5 / 4)
    # Negative scores and -0.0 / 0.0 (the same value) keep their order and ties.
    assert value([-2.0, -0.0, 0.0, 1e-30], [False, True, False, True]) == pytest.approx(3.5 / 4)
    assert math.isnan(value([0.1, 0.2], [True, True])) and math.isnan(value([0.1, 0.2], [False, False]))


def test_ignore_pixels_are_left_out():
    # The ignored pixel would reverse the ranking (highest score, correctly classified) if it counted.
    s = signal_of([0.1, 0.2, 0.9, 5.0], [False, True, True, False], ignore=[False, False, False, True])
    r = s.compute()
    assert r == {"auroc": 1.0, "ece": pytest.approx(abs(0.6 - 1 / 3)), "error_rate": pytest.approx(2 / 3), "pixels": 3}


@pytest.mark.parametrize("draw", ["lognormal", "discrete"])
def test_accumulation_over_batches_equals_the_pairwise_definition(draw):
    rng = np.random.default_rng(0)
    n = 3000
    events = rng.random(n) < 0.3
    if draw == "lognormal":  # BALD-like: many decades, errors a little higher
        scores = np.exp(rng.normal(-6 + 0.5 * events, 2.0))
    else:  # many exact ties (novelty is upsampled nearest: few distinct values)
        scores = rng.integers(0, 20, n) / 20.0 + 0.05 * events
    scores = scores.astype(np.float32)
    pos, neg = scores[events][:, None], scores[~events][None, :]
    pairwise = float(((pos > neg) + 0.5 * (pos == neg)).mean())  # P(error scores higher), ties one half
    s = UncertaintySignal(3)
    for part in np.array_split(np.arange(n), 7):
        s.update(*batch(scores[part], events[part]))
    assert 0.52 < pairwise < 0.8
    assert s.auroc() == pytest.approx(pairwise, abs=1e-12) and auroc(scores, events) == pytest.approx(
        pairwise, abs=1e-12
    )
    assert s.pixels == n and s.compute()["error_rate"] == pytest.approx(events.mean())


def test_ece_and_error_rate_agree_with_the_segmentation_metrics():
    rng = np.random.default_rng(1)
    logits = torch.as_tensor(rng.normal(size=(4, 5, 8, 8)) * 2, dtype=torch.float32)
    probs = logits.softmax(1)
    target = torch.as_tensor(rng.integers(0, 5, (4, 8, 8)))
    target[0, :2] = 255
    scores = torch.as_tensor(rng.random((4, 8, 8)), dtype=torch.float32)
    signal, reference = UncertaintySignal(5, ece_bins=10), SegmentationMetrics(5, bins=10)
    for b in range(4):  # accumulated image by image
        signal.update(probs[b : b + 1], scores[b : b + 1], target[b : b + 1])
    reference.update(probs, target)
    expected = reference.compute()
    r = signal.compute()
    assert r["ece"] == pytest.approx(expected["ece"], abs=1e-12) and r["ece"] > 0
    assert r["error_rate"] == pytest.approx(1 - expected["accuracy"], abs=1e-12)
    assert r["pixels"] == expected["pixels"] == 4 * 64 - 16
    wrong = (probs.argmax(1) != target)[target != 255].numpy()
    assert r["auroc"] == pytest.approx(auroc(scores[target != 255].numpy(), wrong), abs=1e-12)


def test_bad_input_is_reported():
    s = UncertaintySignal(3)
    probs, scores, target = batch([0.1, 0.2], [False, True])
    with pytest.raises(ValueError, match=r"scores \(1, 2\) must have the shape of target \(1, 1, 2\)"):
        s.update(probs, scores[0], target)
    with pytest.raises(ValueError, match=r"probs must be \(B, K, H, W\)"):
        s.update(probs[0], scores, target)
    with pytest.raises(ValueError, match="1 NaN or infinite"):
        s.update(probs, np.array([[[0.1, np.nan]]], np.float32), target)
    assert math.isnan(UncertaintySignal(3).compute()["auroc"]) and UncertaintySignal(3).compute()["pixels"] == 0
