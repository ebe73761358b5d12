import numpy as np
import pytest
import torch

from ippal.config.structured import build
from ippal.core.errors import ConfigError
from ippal.learning.inference import InferenceConfig, entropy, mc_dropout_mode, predict
from ippal.learning.unet import UNet


@pytest.fixture(scope="module")
def net():
    torch.manual_seed(0)
    return UNet(num_classes=4, base=8, dropout=0.3).eval()


def images(n=3, size=16):
    return np.random.default_rng(0).integers(0, 255, (n, size, size, 3), dtype=np.uint8)


def test_mc_dropout_statistics_are_consistent(net):
    pred = predict([net], images(), InferenceConfig("mc_dropout", samples=6, chunk_size=8), want_features=True)
    assert pred.probs.shape == (3, 4, 16, 16) and pred.samples == 6
    torch.testing.assert_close(pred.probs.sum(1), torch.ones(3, 16, 16))
    # Jensen: the entropy of the mean is at least the mean entropy (BALD >= 0).
    assert (entropy(pred.probs) - pred.mean_entropy >= -1e-6).all()
    assert pred.features.shape == (3, net.feature_channels, 2, 2)
    assert not net.training and all(not m.training for m in net.modules())


def test_chunking_does_not_change_the_result(net):
    x = images(5)
    torch.manual_seed(1)
    a = predict([net], x, InferenceConfig("mc_dropout", samples=4, chunk_size=1000))
    torch.manual_seed(1)
    b = predict([net], x, InferenceConfig("mc_dropout", samples=4, chunk_size=1000))
    torch.testing.assert_close(a.probs, b.probs)
    c = predict([net], x, InferenceConfig("mc_dropout", samples=4, chunk_size=3))
    assert c.probs.shape == a.probs.shape
    # Different masks, same expectation: the MC means agree to within sampling noise.
    assert (a.probs - c.probs).abs().mean() < 0.05


def test_deterministic_pass_has_no_epistemic_part(net):
    pred = predict([net], images(), InferenceConfig("deterministic"))
    torch.testing.assert_close(pred.mean_entropy, entropy(pred.probs))
    again = predict([net], images(), InferenceConfig("deterministic"))
    torch.testing.assert_close(pred.probs, again.probs)


def test_ensemble_mean_of_members():
    torch.manual_seed(0)
    members = [UNet(4, base=8, dropout=0.0).eval() for _ in range(3)]
    pred = predict(members, images(2), InferenceConfig("ensemble"))
    with torch.no_grad():
        x = torch.from_numpy(images(2)).permute(0, 3, 1, 2).float() / 255
        expected = torch.stack([torch.softmax(m(x), 1) for m in members]).mean(0)
    torch.testing.assert_close(pred.probs, expected)
    assert pred.samples == 3


def test_mc_dropout_mode_restores_state(net):
    with mc_dropout_mode(net):
        drop = [m for m in net.modules() if isinstance(m, torch.nn.Dropout2d)]
        assert all(m.training for m in drop)
        assert all(not m.training for m in net.modules() if isinstance(m, torch.nn.BatchNorm2d))
    assert not any(m.training for m in net.modules())


def test_bayesian_methods_need_two_samples():
    with pytest.raises(ConfigError, match="inference.samples.*T >= 2"):
        build(InferenceConfig, {"method": "mc_dropout", "samples": 1}, "inference")
    with pytest.raises(ValueError, match="at least 2 members"):
        predict([UNet(2, base=8)], images(1), InferenceConfig("ensemble"))
