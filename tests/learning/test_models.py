import pytest
import torch

from ippal.core.errors import ConfigError, DataError, IppalError
from ippal.learning.erfnet import ERFNet
from ippal.learning.models import NetworkSpec, load_checkpoint, new_checkpoint
from ippal.learning.unet import UNet


@pytest.mark.parametrize("cls,kwargs", [(ERFNet, {"width": 0.25, "dropout": 0.2}), (UNet, {"base": 8})])
def test_shapes_features_and_head_replacement(cls, kwargs):
    net = cls(num_classes=5, **kwargs).eval()
    x = torch.rand(2, 3, 32, 48)
    assert net(x).shape == (2, 5, 32, 48)
    feats = net.encode(x)
    assert feats.shape == (2, net.feature_channels, 4, 6)
    net.replace_classifier(3)
    assert net(x).shape == (2, 3, 32, 48)


def test_erfnet_full_width_parameter_count():
    assert sum(p.numel() for p in ERFNet(6, width=1.0).parameters()) == pytest.approx(2.06e6, rel=0.01)


def test_spec_validates_arguments():
    with pytest.raises(ConfigError, match="model.depth.*one of the parameters of UNet"):
        NetworkSpec.from_config({"_target_": "ippal.learning.unet.UNet", "depth": 3})
    with pytest.raises(ConfigError, match="model._target_.*importable class path; valid model choices"):
        NetworkSpec.from_config({"_target_": "ippal.learning.nope.Net"})


def test_checkpoint_round_trip_and_mismatch_errors(tmp_path):
    spec = NetworkSpec.from_config({"_target_": "ippal.learning.unet.UNet", "base": 8, "ensemble_size": 2})
    ck = new_checkpoint(spec, ["a", "b", "c"], seed=3)
    ck.save(tmp_path / "model.pt")
    again = load_checkpoint(tmp_path / "model.pt", spec, ["a", "b", "c"])
    x = torch.rand(1, 3, 16, 16)
    for m0, m1 in zip(ck.eval().members, again.members, strict=True):
        torch.testing.assert_close(m0(x), m1(x))
    other = NetworkSpec.from_config({"_target_": "ippal.learning.unet.UNet", "base": 16, "ensemble_size": 2})
    with pytest.raises(IppalError, match=r"holds UNet\(base=8\) but the model config asks for UNet\(base=16\)"):
        load_checkpoint(tmp_path / "model.pt", other)
    with pytest.raises(IppalError, match="predicts 3 classes"):
        load_checkpoint(tmp_path / "model.pt", spec, ["a", "b"])
    single = NetworkSpec.from_config({"_target_": "ippal.learning.unet.UNet", "base": 8})
    with pytest.raises(IppalError, match="ensemble of 2"):
        load_checkpoint(tmp_path / "model.pt", single)
    (tmp_path / "bad.pt").write_bytes(b"junk")
    with pytest.raises(DataError, match="bad.pt: not a readable checkpoint"):
        load_checkpoint(tmp_path / "bad.pt")


def test_checkpoint_bytes_are_deterministic(tmp_path):
    spec = NetworkSpec.from_config({"_target_": "ippal.learning.unet.UNet", "base": 8})
    new_checkpoint(spec, ["a", "b"], seed=1).save(tmp_path / "a.pt")
    new_checkpoint(spec, ["a", "b"], seed=1).save(tmp_path / "b.pt")
    assert (tmp_path / "a.pt").read_bytes() == (tmp_path / "b.pt").read_bytes()
