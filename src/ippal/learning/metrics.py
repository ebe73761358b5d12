"""Segmentation metrics accumulated over a test set: confusion matrix, IoU, accuracy, F1, ECE.

Conventions (tested against hand-computed values in tests/learning/test_metrics.py):

* Pixels whose ground truth is the ignore index are excluded from every metric, ECE included.
* IoU_c = TP / (TP + FP + FN). A class absent from both ground truth and prediction has an
  undefined IoU: it is reported as NaN (null in JSON) and left out of the mean (mIoU averages the
  classes that occur in the ground truth or the prediction).
* Pixel accuracy = correctly classified pixels / all valid pixels.
* Macro F1 = mean over classes of F1_c = 2TP / (2TP + FP + FN) (per-class F1, then the mean; absent
  classes excluded as for IoU). The paper's definition; the upstream code instead formed F1 from
  macro precision and recall.
* ECE: confidences (maximum mean probability) in ``bins`` equal-width bins on (0, 1];
  ECE = sum_b (n_b / N) |accuracy_b - confidence_b|.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch


class SegmentationMetrics:
    """Accumulates a confusion matrix and calibration bins; call :meth:`update` per batch."""

    def __init__(self, num_classes: int, ignore_index: int = 255, bins: int = 20) -> None:
        self.num_classes = int(num_classes)
        self.ignore_index = int(ignore_index)
        self.bins = int(bins)
        self.confusion = np.zeros((num_classes, num_classes), np.int64)
        self.bin_count = np.zeros(bins, np.int64)
        self.bin_correct = np.zeros(bins, np.int64)
        self.bin_confidence = np.zeros(bins, np.float64)

    def update(self, probs: torch.Tensor | np.ndarray, target: torch.Tensor | np.ndarray) -> None:
        """Add a batch: ``probs`` (B, K, H, W) probabilities (or (B, H, W) hard labels), ``target`` (B, H, W)."""
        target_t = torch.as_tensor(target).long()
        probs_t = torch.as_tensor(probs)
        if probs_t.dim() == target_t.dim():
            pred = probs_t.long()
            confidence = None
        else:
            confidence, pred = probs_t.float().max(dim=1)
        # Count on the CPU: torch.bincount with weights (the calibration bins) has no deterministic CUDA
        # kernel, and Lightning's deterministic=True refuses it when validation runs on a GPU. A no-op for
        # CPU tensors (the same numbers as before).
        target_t, pred = target_t.cpu(), pred.cpu()
        confidence = None if confidence is None else confidence.cpu()
        valid = target_t != self.ignore_index
        t = target_t[valid]
        p = pred[valid]
        if t.numel() and (int(t.max()) >= self.num_classes or int(t.min()) < 0):
            raise ValueError(
                f"target holds class {int(t.max())} outside [0, {self.num_classes}) "
                f"and is not the ignore index {self.ignore_index}"
            )
        k = self.num_classes
        self.confusion += torch.bincount(t * k + p, minlength=k * k).reshape(k, k).cpu().numpy()
        if confidence is not None:
            c = confidence[valid].double()
            correct = (p == t).long()
            idx = torch.clamp(torch.ceil(c * self.bins).long() - 1, 0, self.bins - 1)
            self.bin_count += torch.bincount(idx, minlength=self.bins).cpu().numpy()
            self.bin_correct += torch.bincount(idx, weights=correct.double(), minlength=self.bins).long().cpu().numpy()
            self.bin_confidence += torch.bincount(idx, weights=c, minlength=self.bins).cpu().numpy()

    def compute(self, class_names: Sequence[str] | None = None) -> dict:
        """mIoU, accuracy, macro F1, ECE and per-class IoU/F1 (NaN for classes absent from both sides)."""
        cm = self.confusion.astype(np.float64)
        tp = np.diag(cm)
        fp = cm.sum(0) - tp
        fn = cm.sum(1) - tp
        union = tp + fp + fn
        with np.errstate(invalid="ignore", divide="ignore"):
            iou = np.where(union > 0, tp / union, np.nan)
            f1 = np.where(union > 0, 2 * tp / (2 * tp + fp + fn), np.nan)
        total = cm.sum()
        names = list(class_names) if class_names is not None else [str(i) for i in range(self.num_classes)]
        result = {
            "miou": float(np.nanmean(iou)) if np.any(union > 0) else float("nan"),
            "accuracy": float(tp.sum() / total) if total > 0 else float("nan"),
            "f1": float(np.nanmean(f1)) if np.any(union > 0) else float("nan"),
            "ece": self.ece(),
            "pixels": int(total),
            "per_class_iou": dict(zip(names, iou.tolist(), strict=True)),
            "per_class_f1": dict(zip(names, f1.tolist(), strict=True)),
            "class_pixels": dict(zip(names, cm.sum(1).astype(int).tolist(), strict=True)),
        }
        return result

    def ece(self) -> float:
        n = self.bin_count.sum()
        if n == 0:
            return float("nan")
        used = self.bin_count > 0
        acc = self.bin_correct[used] / self.bin_count[used]
        conf = self.bin_confidence[used] / self.bin_count[used]
        return float(np.sum(self.bin_count[used] / n * np.abs(acc - conf)))
