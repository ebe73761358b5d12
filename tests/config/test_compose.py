"""conf/ is the source of truth; params.yaml must be exactly its composition."""

import pytest
import yaml
from omegaconf import OmegaConf

from ippal.config.compose import compose
from ippal.config.iterations import iteration_items
from ippal.config.structured import build
from ippal.core.errors import ConfigError
from ippal.world.config import DatasetConfig
from tests.conftest import compose_params


def test_params_yaml_is_in_sync_with_conf(project_root):
    composed = OmegaConf.to_container(compose([], project_root / "conf"))
    committed = yaml.safe_load((project_root / "params.yaml").read_text())
    assert committed == composed, "params.yaml is stale: run `ippal compose`"


def test_iterations_follow_num_missions():
    cfg = compose_params(["num_missions=3"])
    items = OmegaConf.to_container(cfg.iterations)
    assert items == iteration_items(3)
    assert [it["labelled_before"] for it in items] == ["initial", "labelled_00", "labelled_01"]
    assert [it["model_out"] for it in items] == ["model_01", "model_02", "model_03"]


def test_bad_override_is_reported():
    with pytest.raises(ConfigError, match="overrides"):
        compose_params(["dataset=nonexistent"])


@pytest.mark.parametrize("name", ["synthetic", "dubai", "potsdam", "rit18"])
def test_every_dataset_config_validates(name):
    cfg = compose_params([f"dataset={name}"])
    dataset = build(DatasetConfig, cfg.dataset, "dataset")
    assert dataset.name == name
