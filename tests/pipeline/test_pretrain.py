"""The pretrain step on a tiny config: checkpoint, metrics, and its MLflow run."""

import pytest
import torch
from mlflow.tracking import MlflowClient

from ippal.core.jsonio import dumps, read_json
from ippal.learning.models import load_checkpoint
from ippal.pipeline import pretrain, tile_dataset
from ippal.pipeline.common import network_spec
from ippal.pipeline.layout import Layout
from tests.conftest import TINY_DATASET, TINY_TRAINING, compose_params, tracking_overrides


@pytest.fixture(scope="module")
def pretrained(tmp_path_factory):
    root = tmp_path_factory.mktemp("job")
    params = compose_params([*TINY_DATASET, *TINY_TRAINING, *tracking_overrides(root)])
    tile_dataset.run(params, root)
    metrics = pretrain.run(params, root)
    return root, params, metrics


def test_checkpoint_and_metrics(pretrained):
    root, params, metrics = pretrained
    layout = Layout(root)
    ck = load_checkpoint(layout.model(0) / "model.pt", network_spec(params), params.dataset.classes)
    assert ck.meta["stage"] == "pretrain" and ck.meta["train_images"] == 24
    saved = read_json(layout.model(0) / "metrics.json")
    assert saved["pretrain_val"]["miou"] == pytest.approx(metrics["pretrain_val"]["miou"])
    assert set(saved["target_val"]["per_class_iou"]) == set(params.dataset.classes)
    assert saved["pretrain_val_constant_baseline"]["accuracy"] < 1.0
    assert len(read_json(layout.model(0) / "history.json")) == 2


def test_run_is_recorded_in_mlflow(pretrained):
    root, _, metrics = pretrained
    client = MlflowClient(f"sqlite:///{root / 'mlflow.db'}")
    exp = client.get_experiment_by_name("test")
    runs = client.search_runs([exp.experiment_id])
    parent = [r for r in runs if r.data.tags.get("ippal.step") == "experiment"]
    child = [r for r in runs if r.data.tags.get("ippal.step") == "pretrain"]
    assert len(parent) == 1 and len(child) == 1
    run = child[0]
    assert run.data.tags["mlflow.parentRunId"] == parent[0].info.run_id
    assert run.info.status == "FINISHED"
    assert run.data.metrics["pretrain_val/miou"] == pytest.approx(metrics["pretrain_val"]["miou"])
    assert "val/miou" in run.data.metrics and "train/loss" in run.data.metrics
    assert len(client.get_metric_history(run.info.run_id, "val/miou")) == 2
    assert run.data.params["model._target_"] == "ippal.learning.unet.UNet"
    artifacts = {a.path for a in client.list_artifacts(run.info.run_id, "model")}
    assert "model/model.pt" in artifacts


def test_rerun_reuses_the_parent_and_gives_identical_metrics(pretrained):
    root, params, metrics = pretrained
    again = pretrain.run(params, root)
    assert dumps(again["pretrain_val"]) == dumps(metrics["pretrain_val"])
    client = MlflowClient(f"sqlite:///{root / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("test").experiment_id])
    assert sum(r.data.tags.get("ippal.step") == "experiment" for r in runs) == 1
    assert sum(r.data.tags.get("ippal.step") == "pretrain" for r in runs) == 2


def test_different_target_classes_replace_the_head(tmp_path):
    params = compose_params([*TINY_DATASET, *TINY_TRAINING, "tracking.enabled=false"])
    tile_dataset.run(params, tmp_path)
    # Pretend the target had another class set: relabel the validation set's metadata.
    from ippal.core.imageset import ImageSet

    val = ImageSet.load(tmp_path / "data/sets/val")
    val.meta["classes"]["names"] = ["a", "b", "c", "d", "e", "f", "g"]
    val.meta["classes"]["colours"] = [[0, 0, 0]] * 7
    val.save(tmp_path / "data/sets/val")
    metrics = pretrain.run(params, tmp_path)
    ck = load_checkpoint(tmp_path / "data/models/model_00/model.pt")
    assert ck.classes == ("a", "b", "c", "d", "e", "f", "g") and metrics["target_val"] is None
    assert ck.meta["head_replaced"]["from"][0] == "impervious"


def test_random_init_writes_the_seeded_untrained_network(tmp_path):
    """pretrain.enabled=false: model_00 holds exactly the weights new_checkpoint draws from pretrain.seed."""
    from ippal.learning.models import new_checkpoint

    overrides = [*TINY_DATASET, *TINY_TRAINING, "tracking.enabled=false", "pretrain.enabled=false", "pretrain.seed=3"]
    params = compose_params(overrides)
    tile_dataset.run(params, tmp_path)
    metrics = pretrain.run(params, tmp_path)
    layout = Layout(tmp_path)
    saved = load_checkpoint(layout.model(0) / "model.pt", network_spec(params), params.dataset.classes)
    fresh = new_checkpoint(network_spec(params), params.dataset.classes, 3)
    other = new_checkpoint(network_spec(params), params.dataset.classes, 4)
    for member, expected, unlike in zip(saved.members, fresh.members, other.members, strict=True):
        state, want, differ = member.state_dict(), expected.state_dict(), unlike.state_dict()
        assert state.keys() == want.keys()
        assert all(torch.equal(state[k], want[k]) for k in state)
        assert not all(torch.equal(state[k], differ[k]) for k in state)  # the seed matters
    assert saved.meta["init"] == "random" and saved.meta["train_images"] == 0
    assert metrics["steps"] == 0 and read_json(layout.model(0) / "history.json") == []
    assert 0.0 <= metrics["target_val"]["miou"] <= 1.0
    pretrain.run(params, tmp_path)  # deterministic: the same weights again
    again = load_checkpoint(layout.model(0) / "model.pt")
    state, want = again.members[0].state_dict(), fresh.members[0].state_dict()
    assert all(torch.equal(state[k], want[k]) for k in state)
