"""Which network and loss for the 64 px CPU default? And where should MC dropout go?

Part 1 trains each candidate on the pre-training set (``data/sets/pretrain``) for ``--steps`` steps
and reports validation mIoU and per-class IoU on ``pretrain_val``: ERFNet (width 0.5) and the
U-Net, each with plain and inverse-sqrt class-weighted cross-entropy.

Part 2 varies the U-Net's dropout rate and placement and reports how well BALD from MC dropout
(T = 16) separates misclassified from correct pixels of held-out images of the training domain
(AUROC; 0.5 = no better than chance) and of the target domain (riverton ``val``).

Usage (after `dvc repro tile_dataset`): python benchmarks/model_choice.py [--steps 600]
Results are recorded in docs/learning.md.
"""

from __future__ import annotations

import argparse
import contextlib
import io

import numpy as np
import torch

from ippal.acquisition.uncertainty import BALD, bald_from_prediction
from ippal.core.imageset import ImageSet
from ippal.learning.erfnet import ERFNet
from ippal.learning.inference import InferenceConfig, predict
from ippal.learning.models import Checkpoint, NetworkSpec
from ippal.learning.training import TrainConfig, fit
from ippal.learning.unet import UNet, _double_conv
from ippal.pipeline.common import evaluate_checkpoint

CLASSES = ("impervious", "building", "low_vegetation", "tree", "car", "clutter")


def auroc(score: np.ndarray, positive: np.ndarray) -> float:
    order = np.argsort(score, kind="stable")
    ranks = np.empty(len(score))
    ranks[order] = np.arange(1, len(score) + 1)
    n1 = positive.sum()
    n0 = len(positive) - n1
    return float((ranks[positive].sum() - n1 * (n1 + 1) / 2) / max(n1 * n0, 1))


def train(net: torch.nn.Module, train_set, val_set, steps: int, weighting: str, dropout: float) -> Checkpoint:
    spec = NetworkSpec("ippal.learning.unet.UNet", {})
    ck = Checkpoint(spec, CLASSES, [net])
    cfg = TrainConfig(
        batch_size=16, max_steps=steps, val_every_steps=100, patience=100, lr=5e-3, class_weighting=weighting
    )
    with contextlib.redirect_stdout(io.StringIO()):
        fit(ck, train_set, val_set, cfg, 255, seed=0, dropout=dropout)
    return ck


def unet_everywhere(p: float) -> UNet:
    """U-Net variant with dropout after every double convolution but the first."""
    net = UNet(6, base=16, dropout=p)
    net.enc2 = _double_conv(16, 32, p)
    net.dec1 = _double_conv(32, 16, p)
    return net


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=600)
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    train_set = ImageSet.load("data/sets/pretrain", require_labels=True)
    val_set = ImageSet.load("data/sets/pretrain_val", require_labels=True)
    target = ImageSet.load("data/sets/val", require_labels=True)
    deterministic = InferenceConfig("deterministic")

    print(f"Part 1: {args.steps} steps x 16 images, pre-training domain validation set\n")
    print("| network | loss | val mIoU | " + " | ".join(CLASSES) + " |")
    print("|---|---|---|" + "---|" * len(CLASSES))
    for name, make in (
        ("ERFNet width 0.5, p 0.1", lambda: ERFNet(6, width=0.5, dropout=0.1)),
        ("U-Net base 16, p 0.1", lambda: UNet(6, base=16, dropout=0.1)),
    ):
        for weighting in ("none", "inverse_sqrt"):
            torch.manual_seed(0)
            ck = train(make(), train_set, val_set, args.steps, weighting, 0.1)
            m = evaluate_checkpoint(ck, val_set, deterministic, 255)
            per = " | ".join(f"{m['per_class_iou'][c]:.2f}" for c in CLASSES)
            print(f"| {name} | {weighting} | {m['miou']:.3f} | {per} |", flush=True)

    print("\nPart 2: U-Net base 16, inverse-sqrt weighting; BALD (T = 16) vs misclassified pixels\n")
    print(
        "| dropout placement | p | val mIoU | BALD AUROC own domain | BALD AUROC target domain "
        "| mean BALD own / target |"
    )
    print("|---|---|---|---|---|---|")
    variants = [
        ("deep levels (default)", 0.2, lambda p: UNet(6, 16, p)),
        ("deep levels (default)", 0.5, lambda p: UNet(6, 16, p)),
        ("every level but the first", 0.1, unet_everywhere),
        ("every level but the first", 0.3, unet_everywhere),
    ]
    for placement, p, make in variants:
        torch.manual_seed(0)
        ck = train(make(p), train_set, val_set, args.steps, "inverse_sqrt", p)
        miou = evaluate_checkpoint(ck, val_set, deterministic, 255)["miou"]
        scores, means = [], []
        for s in (val_set, target):
            torch.manual_seed(0)
            pred = predict(ck.members, s.images, InferenceConfig("mc_dropout", samples=16), BALD.needs)
            wrong = (pred.labels.numpy() != s.labels).ravel()
            bald = bald_from_prediction(pred).numpy().ravel()
            scores.append(auroc(bald, wrong))
            means.append(float(bald.mean()))
        print(
            f"| {placement} | {p} | {miou:.3f} | {scores[0]:.3f} | {scores[1]:.3f} | {means[0]:.4f} / {means[1]:.4f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
