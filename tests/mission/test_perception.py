"""Perception asks inference for what the acquisition function declares, and refuses a mismatch early."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import ippal.mission.perception as perception_module
from ippal.acquisition.base import Acquisition
from ippal.acquisition.novelty import Novelty
from ippal.acquisition.uncertainty import BALD, PredictiveEntropy
from ippal.core.errors import ConfigError
from ippal.core.imageset import ImageSet
from ippal.learning.inference import InferenceConfig
from ippal.learning.models import NetworkSpec, new_checkpoint
from ippal.mission.perception import Perception
from ippal.pipeline import mission
from tests.conftest import PROJECT_ROOT

CLASSES = ["a", "b", "c"]


def checkpoint(members=1, dropout=0.5):
    spec = NetworkSpec.from_config(
        {"_target_": "ippal.learning.unet.UNet", "base": 8, "dropout": dropout, "ensemble_size": members}
    )
    return new_checkpoint(spec, CLASSES, seed=0)


def images(n=2, size=16):
    return np.random.default_rng(1).integers(0, 255, (n, size, size, 3), dtype=np.uint8)


@pytest.fixture
def spy(monkeypatch):
    """Records every (needs, prediction) Perception gets from ``predict``."""
    calls = []
    real = perception_module.predict

    def recording(members, imgs, config, needs, **kw):
        pred = real(members, imgs, config, needs, **kw)
        calls.append((needs, pred))
        return pred

    monkeypatch.setattr(perception_module, "predict", recording)
    return calls


@pytest.mark.parametrize(
    ("acquisition", "inference", "mean_entropy", "features"),
    [
        (BALD(), InferenceConfig("mc_dropout", samples=3), True, False),
        (PredictiveEntropy(), InferenceConfig("mc_dropout", samples=3), False, False),
        (Novelty(k=1), InferenceConfig("deterministic"), False, True),
    ],
    ids=["bald", "entropy", "novelty"],
)
def test_declared_needs_drive_what_is_computed(spy, acquisition, inference, mean_entropy, features):
    percepts = Perception(checkpoint(), inference, acquisition, seed=0).observe(images())
    ((needs, pred),) = spy
    assert needs == type(acquisition).needs
    assert (pred.mean_entropy is not None) == mean_entropy
    assert (pred.features is not None) == features
    assert all((p.features is not None) == features for p in percepts)
    assert percepts[0].scores.shape == (16, 16) and np.isfinite(percepts[0].scores).all()


def test_bald_with_a_single_pass_is_refused_naming_the_keys():
    expected = (
        r"'inference.method' = 'deterministic': expected .*T >= 2 .*acquisition BALD.*'deterministic' gives T = 1"
    )
    with pytest.raises(ConfigError, match=expected):
        Perception(checkpoint(), InferenceConfig("deterministic"), BALD(), seed=0)
    with pytest.raises(ConfigError, match=r"'model.ensemble_size' = 1: expected at least 2 ensemble members.*BALD"):
        BALD().check_inference(InferenceConfig("ensemble"), 1)
    BALD().check_inference(InferenceConfig("ensemble"), 2)
    PredictiveEntropy().check_inference(InferenceConfig("deterministic"), 1)
    Novelty().check_inference(InferenceConfig("deterministic"), 1)
    with pytest.raises(ConfigError, match=r"'inference.method' = 'mc_dropout'.*model.dropout > 0"):
        Perception(checkpoint(dropout=0.0), InferenceConfig("mc_dropout", samples=3), PredictiveEntropy(), seed=0)


def test_the_mission_stage_reports_the_mismatch_before_loading_anything(tmp_path):
    """An empty project folder: the stage fails on the config, not on the missing world.

    `ippal compose` refuses this config already (tests/config/test_errors.py); DVC's own composition
    (`dvc exp run -S`) does not validate, so the stage checks again.
    """
    from ippal.config.compose import compose

    overrides = ["acquisition=bald_mc", "inference.method=deterministic", "tracking.enabled=false"]
    params = compose(overrides, PROJECT_ROOT / "conf", validate=False)
    with pytest.raises(ConfigError, match=r"inference.method.*'deterministic'.*BALD"):
        mission.run(params, tmp_path, 0)
    assert list(tmp_path.iterdir()) == []


def test_feature_database_hook_defaults():
    for acq in (BALD(), PredictiveEntropy()):
        assert not acq.uses_feature_database and acq.database_pretrain_images == 0
        assert not type(acq).needs.features
        acq.reset_database(3)  # no database: the hooks do nothing
        acq.add_training_features(torch.randn(1, 4, 2, 2))
    novelty = Novelty(pretrain_images=7)
    assert novelty.uses_feature_database and novelty.database_pretrain_images == 7 and Novelty.needs.features
    novelty.add_training_features(torch.randn(2, 4, 2, 2))
    assert len(novelty.db) == 8
    novelty.reset_database(3)
    assert len(novelty.db) == 0
    with pytest.raises(TypeError, match="uses_feature_database needs needs.features"):

        class Broken(Acquisition):  # the class statement itself must fail
            uses_feature_database = True

            def score(self, prediction):
                return prediction.probs[:, 0]


def test_build_feature_database_uses_labelled_and_pretraining_images():
    ck = checkpoint()
    novelty = Novelty(k=1, pretrain_images=3, vectors_per_image=None, dtype="float32")
    perception = Perception(ck, InferenceConfig("deterministic"), novelty, seed=0)
    novelty.add_training_features(torch.randn(5, ck.members[0].feature_channels, 2, 2))  # stale, must go
    earlier, pretrain = ImageSet(images(5)), ImageSet(images(10))
    assert mission.build_feature_database(perception, novelty, earlier, pretrain, seed=1) == 8
    assert len(novelty.db) == 8 * 2 * 2  # 16 px images: 2 x 2 feature pixels each
    # A labelled image's own features are in the database: novelty 0 there.
    assert perception.observe(earlier.images[:1])[0].scores.max() < 1e-3
    assert mission.build_feature_database(perception, novelty, earlier, None, seed=1) == 5
    assert len(novelty.db) == 5 * 2 * 2
