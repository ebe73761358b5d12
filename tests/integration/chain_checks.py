"""Checks of a finished chain that a wrongly wired chain would fail (shared by the integration tests).

Each check recomputes a result from the chain's saved inputs, independently of the step that wrote it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import DictConfig, OmegaConf

from ippal.core.imageset import ImageSet
from ippal.core.seeding import derive_seed
from ippal.labelling.oracle import oracle_labels
from ippal.learning.inference import predict
from ippal.learning.models import load_checkpoint
from ippal.pipeline.common import inference_config
from ippal.uav.camera import Camera, CameraConfig
from ippal.world.world import World


def _miou_and_accuracy(pred: np.ndarray, truth: np.ndarray, num_classes: int, ignore: int) -> tuple[float, float]:
    """mIoU (classes absent from truth and prediction left out) and pixel accuracy, by hand."""
    valid = truth != ignore
    p, t = pred[valid].astype(np.int64), truth[valid].astype(np.int64)
    confusion = np.bincount(t * num_classes + p, minlength=num_classes**2).reshape(num_classes, num_classes)
    tp = np.diag(confusion).astype(float)
    union = confusion.sum(0) + confusion.sum(1) - tp
    iou = tp[union > 0] / union[union > 0]
    return float(iou.mean()), float(tp.sum() / valid.sum())


def assert_chain_consistent(root: Path, params: DictConfig) -> dict:
    """The labelled sets, the curve and the final metrics of a finished chain agree with their inputs.

    * labelled set i holds exactly the images of missions 0..i, in order, with the world's ground truth
      at their poses (oracle mode);
    * ``evaluation.json`` has num_missions + 1 rows, row k trained on the images of missions 0..k-1
      (0, then strictly increasing), and the summary's final/pre-trained figures are its last/first rows;
    * every row's mIoU and accuracy equal a recomputation from the saved checkpoint and test set.

    Returns the evaluation rows.
    """
    num_missions = int(params.num_missions)
    missions = [ImageSet.load(root / f"data/missions/mission_{i:02d}/collected") for i in range(num_missions)]
    counts = [len(m) for m in missions]
    for i in range(num_missions):
        metrics = json.loads((root / f"data/missions/mission_{i:02d}/metrics.json").read_text())
        assert metrics["images"] == counts[i] >= 1, (i, metrics["images"], counts[i])
    if OmegaConf.select(params, "labelling.mode", default="oracle") == "oracle":
        world = World.load(root / "data/world")
        camera = Camera(CameraConfig(**OmegaConf.to_container(params.uav.camera)))
        for i in range(num_missions):
            labelled = ImageSet.load(root / f"data/labelled/labelled_{i:02d}", require_labels=True)
            expected = missions[0]
            for m in missions[1 : i + 1]:
                expected = expected.concatenate(m)
            assert len(labelled) == sum(counts[: i + 1])
            np.testing.assert_array_equal(labelled.images, expected.images)
            np.testing.assert_array_equal(labelled.labels, oracle_labels(expected, world, camera).labels)

    rows = json.loads((root / "metrics/evaluation.json").read_text())["iterations"]
    assert [r["iteration"] for r in rows] == list(range(num_missions + 1))
    assert [r["labelled_images"] for r in rows] == [sum(counts[:k]) for k in range(num_missions + 1)]
    summary = json.loads((root / "metrics/summary.json").read_text())
    assert summary["labelled_images"] == sum(counts)
    for key in ("miou", "accuracy", "f1", "ece"):
        assert summary["final"][key] == rows[-1][key] and summary["pretrained"][key] == rows[0][key]

    assert OmegaConf.select(params, "evaluation.inference", default=None) is None
    inference = inference_config(params)
    test = ImageSet.load(root / "data/sets/test", require_labels=True)
    ignore = int(test.meta["classes"].get("ignore_index", 255))
    for k, row in enumerate(rows):
        checkpoint = load_checkpoint(root / f"data/models/model_{k:02d}/model.pt")
        assert k == 0 or checkpoint.meta["train_images"] == row["labelled_images"]
        torch.manual_seed(derive_seed(int(params.seed), "evaluate", k))  # as the evaluate stage seeds it
        labels = np.concatenate(
            [
                predict(checkpoint.members, test.images[s : s + 32], inference).labels.numpy()
                for s in range(0, len(test), 32)
            ]
        )
        miou, accuracy = _miou_and_accuracy(labels, test.labels, checkpoint.num_classes, ignore)
        assert row["miou"] == pytest.approx(miou, abs=1e-6), (k, row["miou"], miou)
        assert row["accuracy"] == pytest.approx(accuracy, abs=1e-6), (k, row["accuracy"], accuracy)
    return rows
