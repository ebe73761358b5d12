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

:func:`auroc` is exact (``scipy.stats.rankdata``), and :class:`UncertaintySignal` accumulates over
batches by keeping the float32 score and the event of every valid pixel (5 bytes a pixel: 4 MB for 200
images of 64 x 64 px, 80 MB at paper scale, 100 images of 400 x 400 px), so its AUROC is exact too.
We tried a fixed histogram first (scores binned by the top 20 bits of their float32 pattern, a relative
resolution of 2**-11): on the tiny chain the entropy of a barely trained network sits in a narrow band
just below log K, many misclassified/correct pairs shared a bin and the AUROC was off by 0.013; a
resolution that is fine enough everywhere costs as much memory as the scores themselves.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from ippal.learning.metrics import SegmentationMetrics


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
    from scipy.stats import rankdata  # here: composing a config imports every acquisition module

    ranks = rankdata(s, method="average")
    u = ranks[e].sum() - positives * (positives + 1) / 2.0
    return float(u / (positives * negatives))


class UncertaintySignal:
    """Accumulates the AUROC of a score for misclassified pixels, the error rate and the ECE; see the module."""

    def __init__(self, num_classes: int, ignore_index: int = 255, ece_bins: int = 20) -> None:
        self.metrics = SegmentationMetrics(num_classes, ignore_index, ece_bins)
        self.ignore_index = int(ignore_index)
        self.scores: list[np.ndarray] = []
        """Per batch: the float32 scores of its valid pixels."""
        self.wrong: list[np.ndarray] = []
        """Per batch: whether each valid pixel is misclassified."""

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
        self.scores.append(s.astype(np.float32, copy=True))
        self.wrong.append(wrong)

    @property
    def pixels(self) -> int:
        return int(sum(len(w) for w in self.wrong))

    def auroc(self) -> float:
        """Exact AUROC over every batch so far (:func:`auroc`); NaN if every pixel is wrong, or none is."""
        if not self.scores:
            return math.nan
        return auroc(np.concatenate(self.scores), np.concatenate(self.wrong))

    def compute(self) -> dict[str, float | int]:
        """``{"auroc", "ece", "error_rate", "pixels"}`` (NaN where undefined, e.g. no pixels)."""
        pixels = self.pixels
        return {
            "auroc": self.auroc(),
            "ece": self.metrics.ece(),
            "error_rate": float(sum(int(w.sum()) for w in self.wrong) / pixels) if pixels else math.nan,
            "pixels": pixels,
        }
