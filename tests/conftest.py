"""Shared fixtures: the project root, tiny composed configs, the optional real-data folder."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

PROJECT_ROOT = Path(__file__).resolve().parents[1]

os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
os.environ.setdefault("DO_NOT_TRACK", "true")
os.environ.setdefault("DVC_NO_ANALYTICS", "1")
# No progress bars in test output, also in the stage scripts and sweeps the tests start
# (ippal.core.progress; tests of the bars set IPPAL_PROGRESS themselves).
os.environ["IPPAL_PROGRESS"] = "0"

TINY_DATASET = [
    "dataset.world.synthetic.size_px=[320,320]",
    "dataset.holdout.synthetic.size_px=[320,320]",
    "dataset.pretrain.synthetic.size_px=[320,320]",
    "dataset.sets.pretrain=24",
    "dataset.sets.pretrain_val=8",
    "dataset.sets.val=8",
    "dataset.sets.test=12",
    "dataset.sets.val_fraction=0.4",
    "dataset.sets.pretrain_val_fraction=0.4",
    "uav.camera.resolution_px=[32,32]",
]
"""Overrides that shrink the default synthetic dataset to a few seconds of work."""


@pytest.fixture(scope="session")
def project_root() -> Path:
    return PROJECT_ROOT


def compose_params(overrides: list[str] | tuple[str, ...] = ()):
    from ippal.config.compose import compose

    return compose(list(overrides), PROJECT_ROOT / "conf")


@pytest.fixture(scope="session")
def realdata_dir() -> Path:
    """The shared real imagery; tests using it skip (saying why) when it is absent."""
    path = Path(os.environ.get("IPPAL_REALDATA", PROJECT_ROOT.parent / "shared" / "realdata"))
    if not path.is_dir():
        pytest.skip(f"real data folder {path} not found (set IPPAL_REALDATA to run these tests)")
    return path


TINY_TRAINING = [
    "model.base=8",
    "pretrain.train.max_steps=20",
    "pretrain.train.val_every_steps=10",
    "pretrain.train.batch_size=8",
    "train.max_steps=10",
    "train.val_every_steps=5",
    "inference.samples=3",
]
"""Overrides for a few seconds of training."""


def tracking_overrides(tmp_path) -> list[str]:
    return [f"tracking.uri=sqlite:///{tmp_path / 'mlflow.db'}", "tracking.experiment=test"]
