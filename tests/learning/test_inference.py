import numpy as np
import pytest
import torch

from ippal.config.structured import build
from ippal.core.errors import ConfigError
from ippal.learning.inference import (
    InferenceConfig,
    Needs,
    _accumulate,
    entropy,
    mc_dropout_mode,
    predict,
    sample_count,
)
from ippal.learning.unet import UNet


@pytest.fixture(scope="module")
def net():
    torch.manual_seed(0)
    return UNet(num_classes=4, base=8, dropout=0.3).eval()


def images(n=3, size=16):
    return np.random.default_rng(0).integers(0, 255, (n, size, size, 3), dtype=np.uint8)


def test_mc_dropout_statistics_are_consistent(net):
    cfg = InferenceConfig("mc_dropout", samples=6, chunk_size=8)
    pred = predict([net], images(), cfg, Needs(mean_entropy=True, features=True))
    assert pred.probs.shape == (3, 4, 16, 16) and pred.samples == 6
    torch.testing.assert_close(pred.probs.sum(1), torch.ones(3, 16, 16))
    # Jensen: the entropy of the mean is at least the mean entropy (BALD >= 0).
    assert (entropy(pred.probs) - pred.mean_entropy >= -1e-6).all()
    assert pred.features.shape == (3, net.feature_channels, 2, 2)
    assert not net.training and all(not m.training for m in net.modules())


def test_mc_dropout_equals_the_mean_over_explicit_passes(net):
    """T passes computed one by one (their own masks) give the same mean and mean entropy."""
    x = images(3)
    torch.manual_seed(7)
    pred = predict([net], x, InferenceConfig("mc_dropout", samples=5, chunk_size=1000), Needs(mean_entropy=True))
    # With one batch of 3 images x 5 copies, image i's copy t is row 5 i + t of a single forward.
    torch.manual_seed(7)
    with torch.no_grad(), mc_dropout_mode(net):
        t = torch.from_numpy(x).permute(0, 3, 1, 2).float() / 255
        rows = torch.softmax(net(t.repeat_interleave(5, 0)), 1)
    per_sample = [[rows[5 * i + k] for k in range(5)] for i in range(3)]
    mean = torch.stack([sum(ps) / 5 for ps in per_sample])
    mean_entropy = torch.stack([sum(-(p * torch.log(p)).sum(0) for p in ps) / 5 for ps in per_sample])
    torch.testing.assert_close(pred.probs, mean)
    torch.testing.assert_close(pred.mean_entropy, mean_entropy, atol=1e-5, rtol=1e-5)
    assert not torch.equal(rows[0], rows[1]), "the copies of an image differ (dropout samples)"


@pytest.mark.parametrize("chunk", [1, 3, 1000])
def test_chunking_does_not_change_the_accumulated_statistics(net, chunk):
    """With a deterministic forward every chunking (split repeats, partial batches) must give exactly
    the single pass: each image's probabilities, and mean entropy = entropy of the mean."""
    x = torch.from_numpy(images(5)).permute(0, 3, 1, 2).float() / 255
    with torch.no_grad():
        single = torch.softmax(net.eval()(x), 1)
    probs, mean_entropy = _accumulate(net.eval(), x, 4, chunk, True)
    torch.testing.assert_close(probs, single, atol=1e-6, rtol=1e-5)
    torch.testing.assert_close(mean_entropy, entropy(single), atol=1e-5, rtol=1e-5)


def test_mc_dropout_chunking_keeps_the_expectation(net):
    x = images(5)
    torch.manual_seed(1)
    a = predict([net], x, InferenceConfig("mc_dropout", samples=8, chunk_size=1000))
    c = predict([net], x, InferenceConfig("mc_dropout", samples=8, chunk_size=3))
    # Different masks, same expectation: the MC means agree to within sampling noise.
    assert 0 < (a.probs - c.probs).abs().mean() < 0.02


def test_deterministic_pass_has_no_epistemic_part(net):
    pred = predict([net], images(), InferenceConfig("deterministic"), Needs(mean_entropy=True))
    torch.testing.assert_close(pred.mean_entropy, entropy(pred.probs))
    with torch.no_grad():
        direct = torch.softmax(net(torch.from_numpy(images()).permute(0, 3, 1, 2).float() / 255), 1)
    torch.testing.assert_close(pred.probs, direct)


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


def test_predict_computes_exactly_what_is_asked_for(net):
    cfg = InferenceConfig("mc_dropout", samples=4)
    torch.manual_seed(3)
    full = predict([net], images(), cfg, Needs(mean_entropy=True, features=True))
    torch.manual_seed(3)
    bare = predict([net], images(), cfg)
    assert bare.mean_entropy is None and bare.features is None and bare.samples == 4
    torch.testing.assert_close(bare.probs, full.probs, rtol=0, atol=0)  # same masks, same mean
    feats = predict([net], images(), InferenceConfig("deterministic"), Needs(features=True))
    assert feats.mean_entropy is None and feats.features.shape == (3, net.feature_channels, 2, 2)


def test_sample_count_per_method():
    assert sample_count(InferenceConfig("deterministic"), 3) == 1
    assert sample_count(InferenceConfig("mc_dropout", samples=5), 1) == 5
    assert sample_count(InferenceConfig("ensemble"), 3) == 3


# --------------------------------------------------------------------------- compute settings
from ippal.learning.erfnet import ERFNet  # noqa: E402


class _Opaque(torch.nn.Module):
    """The same network without ``mc_prefix``: MC dropout runs full passes."""

    def __init__(self, inner: torch.nn.Module) -> None:
        super().__init__()
        self.inner = inner

    def forward(self, x):
        return self.inner(x)


@pytest.mark.parametrize("make", [lambda: UNet(4, 8, 0.3), lambda: ERFNet(4, 0.25, 0.3)], ids=["unet", "erfnet"])
def test_mc_prefix_runs_once_per_image_and_draws_the_masks_of_full_passes(make):
    torch.manual_seed(0)
    net = make().eval()
    x = images(3, 32)
    with torch.no_grad():
        t = torch.rand(2, 3, 32, 32)
        assert torch.equal(net.mc_suffix(net.mc_prefix(t)), net(t))
    first = net.enc1 if isinstance(net, UNet) else net.encoder[0]
    batches: list[int] = []
    hook = first.register_forward_hook(lambda m, i, o: batches.append(i[0].shape[0]))
    cfg = InferenceConfig("mc_dropout", samples=6, chunk_size=12)
    torch.manual_seed(3)
    cached = predict([net], x, cfg, Needs(mean_entropy=True))
    hook.remove()
    # 12 // 6 = 2 images per batch: the dropout-free first layer sees 2 + 1 images, not 18 copies.
    assert batches == [2, 1]
    torch.manual_seed(3)
    full = predict([_Opaque(net)], x, cfg, Needs(mean_entropy=True))
    torch.testing.assert_close(cached.probs, full.probs, atol=1e-6, rtol=1e-5)
    torch.testing.assert_close(cached.mean_entropy, full.mean_entropy, atol=1e-5, rtol=1e-5)


def test_channels_last_changes_only_rounding_and_restores_the_layout(net):
    x = images(4, 32)
    for method in ("deterministic", "mc_dropout"):
        torch.manual_seed(5)
        a = predict([net], x, InferenceConfig(method, samples=4))
        torch.manual_seed(5)
        b = predict([net], x, InferenceConfig(method, samples=4, channels_last=True))
        torch.testing.assert_close(a.probs, b.probs, atol=1e-5, rtol=1e-4)
    conv = next(m for m in net.modules() if isinstance(m, torch.nn.Conv2d))
    assert conv.weight.is_contiguous(), "the network is handed back in the standard layout"


def test_bf16_autocast_is_an_approximation_of_float32(net):
    x = images(4, 32)
    a = predict([net], x, InferenceConfig("deterministic"))
    b = predict([net], x, InferenceConfig("deterministic", precision="bf16-mixed", channels_last=True))
    assert b.probs.dtype == torch.float32
    torch.testing.assert_close(b.probs.sum(1), torch.ones(4, 32, 32))
    diff = (a.probs - b.probs).abs()
    assert 0 < diff.max() < 0.05, "bfloat16 rounds (so it differs), by little"


def test_unknown_precision_is_a_config_error():
    with pytest.raises(ConfigError, match="precision"):
        build(InferenceConfig, {"method": "deterministic", "precision": "fp8"}, "inference")


def test_unknown_training_precision_is_a_config_error():
    from ippal.learning.training import TrainConfig

    with pytest.raises(ConfigError, match="precision"):
        build(TrainConfig, {"precision": "fp8"}, "train")
