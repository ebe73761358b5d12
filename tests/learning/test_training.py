"""Training through Lightning on small synthetic data: convergence, uncertainty, and bad input."""

import numpy as np
import pytest
import torch

from ippal.acquisition.uncertainty import bald_from_prediction
from ippal.core.errors import IppalError
from ippal.core.imageset import ImageSet
from ippal.learning.inference import InferenceConfig, predict
from ippal.learning.models import NetworkSpec, new_checkpoint
from ippal.learning.training import TrainConfig, TrainingDiverged, class_weights, fit, paper_weight_decay
from ippal.pipeline.common import constant_baseline, evaluate_checkpoint
from ippal.uav.camera import Camera, CameraConfig
from ippal.uav.sampling import sample_poses
from ippal.world.synthetic.generator import generate_world

SPEC = NetworkSpec.from_config({"_target_": "ippal.learning.unet.UNet", "base": 8, "dropout": 0.5})
FAST = TrainConfig(batch_size=16, max_steps=400, val_every_steps=100, patience=3, lr=5e-3)


@pytest.fixture(scope="module")
def data():
    world = generate_world("riverton", (500, 500), 0.5, seed=11)
    camera = Camera(CameraConfig(altitude_m=8.0, resolution_px=(32, 32)))
    rng = np.random.default_rng(0)
    w, h = world.size_m
    train_poses = sample_poses(camera, (0, 0, w, 0.6 * h), 200, rng)
    test_poses = sample_poses(camera, (0, 0.6 * h, w, h), 60, rng)
    sets = []
    for poses in (train_poses, test_poses):
        images, labels, _ = camera.capture_many(world, poses)
        sets.append(ImageSet(images, labels))
    return sets


@pytest.fixture(scope="module")
def trained(data):
    train, test = data
    ck = new_checkpoint(SPEC, [f"c{i}" for i in range(6)], seed=0)
    result = fit(ck, train, test, FAST, 255, seed=0, dropout=0.5)
    return ck, result


def test_training_learns_and_keeps_the_best_state(trained, data):
    """Measured: untrained 0.07, constant class 0.05, first check 0.12, best 0.39 validation mIoU."""
    ck, result = trained
    train, test = data
    names = [f"c{i}" for i in range(6)]
    scores = [h["val_miou"] for h in result.history]
    assert result.best["miou"] == pytest.approx(max(scores))
    # The kept network is the one that scored best (deterministic pass on the validation set).
    kept = evaluate_checkpoint(ck, test, InferenceConfig("deterministic"), 255)
    assert kept["miou"] == pytest.approx(result.best["miou"], abs=1e-6)
    # It learned: far above the untrained network and the most frequent class, and above its first check.
    untrained = evaluate_checkpoint(new_checkpoint(SPEC, names, seed=0), test, InferenceConfig("deterministic"), 255)
    constant = constant_baseline(train.labels, test, 6, 255, names)
    assert result.best["miou"] > max(untrained["miou"], constant["miou"]) + 0.2
    assert result.best["miou"] > scores[0] + 0.15
    assert ck.meta["weight_decay"] == pytest.approx(paper_weight_decay(0.5, 200))


def test_bald_is_higher_on_misclassified_pixels(trained, data):
    ck, _ = trained
    _, test = data
    torch.manual_seed(0)
    pred = predict(ck.members, test.images, InferenceConfig("mc_dropout", samples=16))
    bald = bald_from_prediction(pred).numpy()
    wrong = pred.labels.numpy() != test.labels
    assert 0.05 < wrong.mean() < 0.95
    assert bald[wrong].mean() > 1.3 * bald[~wrong].mean()


def test_training_is_deterministic(data):
    train, test = data
    cfg = TrainConfig(batch_size=8, max_steps=20, val_every_steps=10, lr=5e-3)
    results = []
    for _ in range(2):
        ck = new_checkpoint(SPEC, [f"c{i}" for i in range(6)], seed=5)
        fit(ck, train.subset(range(24)), test.subset(range(8)), cfg, 255, seed=5, dropout=0.2)
        results.append(torch.cat([p.flatten() for p in ck.members[0].parameters()]))
    torch.testing.assert_close(results[0], results[1], rtol=0, atol=0)


def test_bad_input_stops_with_a_message(data):
    train, test = data
    ck = new_checkpoint(SPEC, [f"c{i}" for i in range(6)], seed=0)
    with pytest.raises(IppalError, match="training set is empty"):
        fit(ck, train.subset([]), test, FAST, 255, 0, 0.2)
    with pytest.raises(IppalError, match="must be labelled"):
        fit(ck, ImageSet(train.images[:4]), test, FAST, 255, 0, 0.2)
    boom = TrainConfig(batch_size=8, max_steps=30, val_every_steps=30, lr=1e12, weight_decay=0.0)
    with pytest.raises(TrainingDiverged, match="training loss is (nan|inf)"):
        fit(ck, train.subset(range(16)), test.subset(range(4)), boom, 255, 0, 0.2)


def test_class_weights_inverse_sqrt():
    labels = np.array([0] * 90 + [1] * 10 + [255] * 5, np.uint8)
    w = class_weights(labels, 3, 255, "inverse_sqrt").numpy()
    assert w[2] == 0.0
    assert w[1] / w[0] == pytest.approx(3.0)
    assert 0.9 * w[0] + 0.1 * w[1] == pytest.approx(1.0)
    assert class_weights(labels, 3, 255, "none") is None
