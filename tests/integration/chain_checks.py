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

from ippal.acquisition.controls import RandomScore
from ippal.acquisition.signal import auroc
from ippal.core.imageset import ImageSet
from ippal.core.seeding import derive_seed
from ippal.labelling.oracle import oracle_labels
from ippal.learning.inference import predict
from ippal.learning.metrics import SegmentationMetrics
from ippal.learning.models import load_checkpoint
from ippal.mission.perception import Perception
from ippal.mission.predictions import MissionPredictions
from ippal.pipeline import mission
from ippal.pipeline.common import inference_config
from ippal.pipeline.label_cost import checked_cost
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


def assert_labels_consistent(labelled: ImageSet, truth: np.ndarray, params: DictConfig) -> None:
    """A labelled set against the world's ground truth ``truth`` (N, H, W) and its recorded cost.

    Dense labels are the ground truth; sparse point labels agree with it wherever they are set (superpixel
    labels, one majority class per region, mostly), each image's
    labelled pixels are at most its ``human_pixels`` (point annotators: exactly the budget); pseudo
    labels never cover a human-labelled pixel and ``pseudo_correct`` counts those equal to the truth;
    ``meta["cost"]`` sums the records.
    """
    ignore = labelled.ignore_index
    assert labelled.labels is not None
    has = labelled.labels != ignore
    annotator = str(OmegaConf.select(params, "annotator.name", default="dense"))
    if annotator == "superpixels":  # one class per region, its majority: most pixels agree, not all
        assert (labelled.labels[has] == truth[has]).mean() > 0.5
    else:
        np.testing.assert_array_equal(labelled.labels[has], truth[has])
    human = np.array([r["human_pixels"] for r in labelled.records])
    assert (has.reshape(len(labelled), -1).sum(axis=1) <= human).all()
    if annotator == "dense":
        np.testing.assert_array_equal(labelled.labels, truth)
        assert (human == truth[0].size).all() and all(r["clicks"] is None for r in labelled.records)
    elif annotator in ("random", "uncertainty", "impurity"):
        assert (human == max(1, round(float(OmegaConf.select(params, "annotator.fraction")) * truth[0].size))).all()
    pseudo_pixels = np.zeros(len(labelled), np.int64)
    if labelled.pseudo_labels is not None:
        pseudo = labelled.pseudo_labels != ignore
        assert not (pseudo & has).any()
        pseudo_pixels = pseudo.reshape(len(labelled), -1).sum(axis=1)
        correct = (pseudo & (labelled.pseudo_labels == truth)).reshape(len(labelled), -1).sum(axis=1)
        assert [r["pseudo_correct"] for r in labelled.records] == correct.tolist()
    assert [r["pseudo_pixels"] for r in labelled.records] == pseudo_pixels.tolist()
    cost = labelled.meta["cost"]
    assert cost["images"] == len(labelled) and cost["human_pixels"] == int(human.sum())
    assert cost["pseudo_pixels"] == int(pseudo_pixels.sum())


def assert_chain_consistent(root: Path, params: DictConfig) -> dict:
    """The labelled sets, the curve and the final metrics of a finished chain agree with their inputs.

    * labelled set i holds exactly the images of missions 0..i, in order, with the world's ground truth
      at their poses where labelled, and its recorded cost (oracle mode; :func:`assert_labels_consistent`);
    * ``evaluation.json`` has num_missions + 1 rows, row k trained on the images of missions 0..k-1
      (0, then strictly increasing), and the summary's final/pre-trained figures are its last/first rows;
    * every row's mIoU and accuracy equal a recomputation from the saved checkpoint and test set;
    * every mission's signal (:func:`assert_signal_consistent`) and its copy in the evaluation rows.

    Returns the evaluation rows.
    """
    num_missions = int(params.num_missions)
    missions = [ImageSet.load(root / f"data/missions/mission_{i:02d}/collected") for i in range(num_missions)]
    counts = [len(m) for m in missions]
    for i in range(num_missions):
        metrics = json.loads((root / f"data/missions/mission_{i:02d}/metrics.json").read_text())
        assert metrics["images"] == counts[i] >= 1, (i, metrics["images"], counts[i])
        predictions = MissionPredictions.load(root / f"data/missions/mission_{i:02d}/predictions")
        assert len(predictions) == counts[i] and predictions.classes.shape[1:] == missions[i].image_size
        assert (predictions.classes < predictions.num_classes).all()
        assert (predictions.entropy >= -1e-6).all() and (
            predictions.entropy <= np.log(predictions.num_classes) + 1e-5
        ).all()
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
            assert_labels_consistent(labelled, oracle_labels(expected, world, camera).labels, params)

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
        # The label cost the labelled set recorded, through retrain's checkpoint meta (null where not recorded).
        labelled = root / f"data/labelled/labelled_{k - 1:02d}"
        cost = checked_cost(ImageSet.load(labelled).meta.get("cost"), labelled) if k else None
        assert checkpoint.meta.get("label_cost") == cost
        assert row["labelled_pixels"] == (0 if k == 0 else (cost or {}).get("human_pixels"))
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
    assert_signal_consistent(root, params, rows, summary, missions)
    return rows


def assert_signal_consistent(
    root: Path, params: DictConfig, rows: list[dict], summary: dict, missions: list[ImageSet]
) -> None:
    """Each mission's ``signal`` in metrics.json, recomputed where its inputs allow; evaluate's copies.

    * ``collected``: the pixels are the non-ignore pixels of the world's labels at the collected poses;
    * ``test``: for functions without a feature database (whose state after the flight is not saved),
      AUROC, ECE and error rate recomputed from the checkpoint, the first ``evaluation.signal_images``
      test images and the stage's seed, with the exact (rank-based) AUROC;
    * ``evaluation.json`` row k carries mission k's signal (the last model flies none: null), and the
      summary the means over missions.
    """
    num_missions = int(params.num_missions)
    world = World.load(root / "data/world")
    camera = Camera(CameraConfig(**OmegaConf.to_container(params.uav.camera)))
    ignore = world.classes.ignore_index
    test = ImageSet.load(root / "data/sets/test", require_labels=True)
    n_test = min(int(OmegaConf.select(params, "evaluation.signal_images", default=64)), len(test))
    assert n_test > 0
    test = test.subset(np.arange(n_test))
    inference = inference_config(params)
    bins = int(OmegaConf.select(params, "evaluation.ece_bins", default=20))
    signals = []
    for i in range(num_missions):
        signal = json.loads((root / f"data/missions/mission_{i:02d}/metrics.json").read_text())["signal"]
        signals.append(signal)
        truth = oracle_labels(missions[i], world, camera).labels
        assert signal["collected"]["pixels"] == int((truth != ignore).sum()) > 0, i
        assert 0 <= signal["collected"]["error_rate"] <= 1 and 0 <= signal["collected"]["ece"] <= 1
        assert signal["collected"]["auroc"] is None or 0 <= signal["collected"]["auroc"] <= 1
        assert signal["test"]["pixels"] == int((test.labels != ignore).sum()), i
        acquisition = mission.build_acquisition(params)
        if acquisition.uses_feature_database or isinstance(acquisition, RandomScore):
            # Stateful scores (the mission's feature database; the random control's generator and running
            # mean after the flight) are not recomputed from scratch here.
            assert 0 <= signal["test"]["auroc"] <= 1
            continue
        checkpoint = load_checkpoint(root / f"data/models/model_{i:02d}/model.pt")
        perception = Perception(checkpoint, inference, acquisition, derive_seed(int(params.seed), "signal", i))
        percepts = [
            p for s in range(0, n_test, mission.BATCH) for p in perception.observe(test.images[s : s + mission.BATCH])
        ]
        probs = np.stack([p.probs for p in percepts])
        scores = np.stack([p.scores for p in percepts])
        valid = test.labels != ignore
        wrong = probs.argmax(1) != test.labels
        reference = SegmentationMetrics(checkpoint.num_classes, ignore, bins)
        reference.update(probs, test.labels)
        assert signal["test"]["auroc"] == pytest.approx(auroc(scores[valid], wrong[valid]), abs=1e-9), i
        assert signal["test"]["ece"] == pytest.approx(reference.ece(), abs=1e-9), i
        assert signal["test"]["error_rate"] == pytest.approx(wrong[valid].mean(), abs=1e-9), i
    assert [r["signal"] for r in rows] == [*signals, None]
    means = summary["signal"]
    assert means["missions"] == num_missions
    assert means["test_auroc"] == pytest.approx(np.mean([s["test"]["auroc"] for s in signals]))
    assert means["collected_error_rate"] == pytest.approx(np.mean([s["collected"]["error_rate"] for s in signals]))
