"""The signal of an acquisition score: does it rank the pixels the network gets wrong above the others?

For a batch of images with mean class probabilities ``probs`` (B, K, H, W), per-pixel scores
``scores`` (B, H, W) (BALD, entropy, novelty, ...; higher = more useful) and ground truth ``target``
(B, H, W), the *event* of a pixel is "misclassified by the argmax of the mean prediction". Pixels whose
ground truth is the ignore index are left out of everything.

* ``auroc``: the area under the ROC curve of the score for the event, i.e. the probability that a
  misclassified pixel scores higher than a correctly classified one, ties counting one half
  (Mann-Whitney U with average ranks). 0.5 is chance, 1 a perfect ranking, 0 a reversed one; NaN when
  every pixel is misclassified or none is.
* ``error_rate``: misclassified / valid pixels; ``pixels``: the valid pixels.
* ``ece``: the expected calibration error of the mean prediction, computed by
  :class:`~ippal.learning.metrics.SegmentationMetrics` (the same bins and definition as the test metrics).

:func:`auroc` is exact (``scipy.stats.rankdata``). :class:`UncertaintySignal` accumulates over batches
in a fixed histogram instead, so memory does not grow with the pixels (paper scale: 100 images of
400 x 400 px are 16 M pixels per mission; the histogram is 2 x 2**20 counts, 16 MiB): each score is
binned by the top 20 bits of its float32 pattern (sign, exponent and 11 mantissa bits, mapped so that
the key order is the value order). The bins are logarithmic: a bin is at most 2**-11 (0.05 %) of the
scores in it wide, at every magnitude, so BALD values of 1e-6 and of 1 are resolved alike and no range
has to be known in advance. Scores in the
same bin count as ties; the histogram AUROC differs from the exact one by at most
:meth:`UncertaintySignal.auroc_error_bound` (half the fraction of misclassified/correct pairs sharing a
bin), which tests/learning/test_signal.py checks against :func:`auroc` on random data.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from scipy.stats import rankdata

from ippal.learning.metrics import SegmentationMetrics

KEY_BITS = 20
"""Bits of the float32 pattern kept as the histogram key (2**20 bins, 8 MiB of counts per event class)."""


def auroc(scores: np.ndarray, events: np.ndarray) -> float:
    """Exact AUROC of ``scores`` for the boolean ``events`` (same shape, any), ties as average ranks.

    NaN when ``events`` is all True or all False (one class of the event is empty).
    """
    s = np.asarray(scores, np.float64).ravel()
    e = np.asarray(events, bool).ravel()
    if s.shape != e.shape:
        raise ValueError(f"scores ({np.shape(scores)}) and events ({np.shape(events)}) differ in shape")
    positives = int(e.sum())
    negatives = e.size - positives
    if positives == 0 or negatives == 0:
        return math.nan
    ranks = rankdata(s, method="average")
    u = ranks[e].sum() - positives * (positives + 1) / 2.0
    return float(u / (positives * negatives))


def score_keys(scores: np.ndarray) -> np.ndarray:
    """Order-preserving histogram keys (uint32 in [0, 2**KEY_BITS)) of float ``scores``, any shape.

    ``a < b`` implies ``key(a) <= key(b)``; equal scores get equal keys (-0.0 and 0.0 included).
    """
    s = np.ascontiguousarray(scores, dtype=np.float32) + np.float32(0.0)  # -0.0 + 0.0 = +0.0
    bits = s.view(np.uint32)
    negative = (bits >> np.uint32(31)).astype(bool)
    ordered = np.where(negative, ~bits, bits | np.uint32(0x80000000))
    return ordered >> np.uint32(32 - KEY_BITS)


class UncertaintySignal:
    """Accumulates the AUROC of a score for misclassified pixels, the error rate and the ECE; see the module."""

    def __init__(self, num_classes: int, ignore_index: int = 255, ece_bins: int = 20) -> None:
        self.metrics = SegmentationMetrics(num_classes, ignore_index, ece_bins)
        self.ignore_index = int(ignore_index)
        self.wrong = np.zeros(1 << KEY_BITS, np.int64)
        """Misclassified pixels per score bin."""
        self.right = np.zeros(1 << KEY_BITS, np.int64)
        """Correctly classified pixels per score bin."""

    def update(
        self, probs: np.ndarray | torch.Tensor, scores: np.ndarray | torch.Tensor, target: np.ndarray | torch.Tensor
    ) -> None:
        """Add a batch: ``probs`` (B, K, H, W) mean probabilities, ``scores`` and ``target`` (B, H, W)."""
        probs_t = torch.as_tensor(probs).detach().cpu()
        scores_a = torch.as_tensor(scores).detach().cpu().float().numpy()
        target_t = torch.as_tensor(target).detach().cpu().long()
        if probs_t.dim() != 4 or target_t.shape != probs_t.shape[:1] + probs_t.shape[2:]:
            raise ValueError(
                f"probs must be (B, K, H, W) and target (B, H, W) of the same B, H, W; got probs "
                f"{tuple(probs_t.shape)} and target {tuple(target_t.shape)}"
            )
        if scores_a.shape != tuple(target_t.shape):
            raise ValueError(f"scores {scores_a.shape} must have the shape of target {tuple(target_t.shape)}")
        self.metrics.update(probs_t, target_t)  # checks the classes; the ECE and the confusion matrix
        valid = (target_t != self.ignore_index).numpy()
        s = scores_a[valid]
        if not np.isfinite(s).all():
            raise ValueError(f"acquisition scores hold {int((~np.isfinite(s)).sum())} NaN or infinite values")
        # The same argmax as SegmentationMetrics, so that error_rate is 1 - its accuracy.
        wrong = (probs_t.float().max(dim=1).indices != target_t).numpy()[valid]
        keys = score_keys(s)
        self.wrong += np.bincount(keys[wrong], minlength=self.wrong.size)
        self.right += np.bincount(keys[~wrong], minlength=self.right.size)

    @property
    def pixels(self) -> int:
        return int(self.wrong.sum() + self.right.sum())

    def auroc(self) -> float:
        """Histogram AUROC (ties within a bin count one half); NaN if no pixel or every pixel is wrong/right."""
        n_wrong, n_right = float(self.wrong.sum()), float(self.right.sum())
        if n_wrong == 0 or n_right == 0:
            return math.nan
        right = self.right.astype(np.float64)
        right_below = np.cumsum(right) - right
        return float(np.dot(self.wrong.astype(np.float64), right_below + 0.5 * right) / (n_wrong * n_right))

    def auroc_error_bound(self) -> float:
        """Largest possible |histogram AUROC - exact AUROC|: half the fraction of wrong/right pairs in one bin."""
        n_wrong, n_right = float(self.wrong.sum()), float(self.right.sum())
        if n_wrong == 0 or n_right == 0:
            return math.nan
        return float(0.5 * np.dot(self.wrong.astype(np.float64), self.right) / (n_wrong * n_right))

    def compute(self) -> dict[str, float | int]:
        """``{"auroc", "ece", "error_rate", "pixels"}`` (NaN where undefined, e.g. no pixels)."""
        pixels = self.pixels
        return {
            "auroc": self.auroc(),
            "ece": self.metrics.ece(),
            "error_rate": float(self.wrong.sum() / pixels) if pixels else math.nan,
            "pixels": pixels,
        }
