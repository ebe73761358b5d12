"""Metrics against hand-computed values."""

import math

import numpy as np
import pytest
import torch

from ippal.learning.metrics import SegmentationMetrics


def test_confusion_based_metrics_by_hand():
    # Ground truth and prediction over 3 classes; 255 is ignored.
    target = np.array([[0, 0, 1, 1, 2, 255]])
    pred = np.array([[0, 1, 1, 1, 0, 2]])
    m = SegmentationMetrics(3, ignore_index=255)
    m.update(pred, target)
    r = m.compute(["a", "b", "c"])
    # class a: TP 1, FP 1 (the c pixel), FN 1 -> IoU 1/3; b: TP 2, FP 1, FN 0 -> 2/3; c: TP 0, FN 1 -> 0
    assert r["per_class_iou"] == pytest.approx({"a": 1 / 3, "b": 2 / 3, "c": 0.0})
    assert r["miou"] == pytest.approx((1 / 3 + 2 / 3 + 0) / 3)
    assert r["accuracy"] == pytest.approx(3 / 5)
    # F1_c = 2TP / (2TP + FP + FN): a 2/4, b 4/5, c 0
    assert r["f1"] == pytest.approx((0.5 + 0.8 + 0.0) / 3)
    assert r["pixels"] == 5


def test_class_absent_from_both_sides_is_nan_and_excluded():
    m = SegmentationMetrics(3)
    m.update(np.array([[0, 1]]), np.array([[0, 1]]))
    r = m.compute()
    assert math.isnan(r["per_class_iou"]["2"])
    assert r["miou"] == 1.0 and r["f1"] == 1.0


def test_class_absent_from_ground_truth_but_predicted_counts_as_zero():
    m = SegmentationMetrics(3)
    m.update(np.array([[0, 2]]), np.array([[0, 1]]))
    r = m.compute()
    assert r["per_class_iou"] == pytest.approx({"0": 1.0, "1": 0.0, "2": 0.0})


def test_ece_by_hand_with_ignore_masked():
    # Four valid pixels: confidences 0.9 (correct), 0.9 (wrong), 0.6 (correct), 0.6 (correct); one
    # ignored pixel that would be wrong and confident.
    probs = torch.tensor([[[[0.9, 0.1, 0.6, 0.4, 0.99]], [[0.1, 0.9, 0.4, 0.6, 0.01]]]])
    target = torch.tensor([[[0, 0, 0, 1, 255]]])
    m = SegmentationMetrics(2, ignore_index=255, bins=10)
    m.update(probs, target)
    # bin (0.8, 0.9]: acc 1/2, conf 0.9 -> gap 0.4; bin (0.5, 0.6]: acc 1, conf 0.6 -> gap 0.4
    assert m.ece() == pytest.approx(0.5 * 0.4 + 0.5 * 0.4)
    assert m.compute()["accuracy"] == pytest.approx(3 / 4)


def test_accumulation_equals_one_big_batch():
    rng = np.random.default_rng(0)
    probs = rng.dirichlet(np.ones(4), size=(6, 5, 5)).transpose(0, 3, 1, 2)
    target = rng.integers(0, 4, (6, 5, 5))
    a, b = SegmentationMetrics(4), SegmentationMetrics(4)
    a.update(torch.tensor(probs), target)
    for i in range(6):
        b.update(torch.tensor(probs[i : i + 1]), target[i : i + 1])
    assert a.compute() == b.compute()


def test_out_of_range_target_is_reported():
    m = SegmentationMetrics(2)
    with pytest.raises(ValueError, match="outside"):
        m.update(np.array([[0]]), np.array([[5]]))
