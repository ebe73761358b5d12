"""The tiny chain in-process with every acquisition function, the map-based planners and the mapping options."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ippal.core.imageset import ImageSet
from ippal.learning.models import load_checkpoint
from ippal.pipeline.chain import run_chain
from tests.conftest import compose_params
from tests.integration.chain_checks import assert_chain_consistent

VARIANTS = {
    "ensemble+mcts": ["acquisition=bald_ensemble", "model.ensemble_size=2", "planner=mcts", "planner.simulations=50"],
    "entropy+frontier": ["acquisition=entropy", "planner=frontier"],
    "novelty+local+stream": ["acquisition=novelty", "planner=local", "mapping.sensor_rate_hz=0.5"],
    "bald+cmaes+no-prior": ["planner=cmaes", "planner.maxiter=5", "mapping.informed_prior=false"],
    "random+frontier": ["acquisition=random", "planner=frontier"],
    "uncertainty-pixels+pseudo": [
        "annotator=uncertainty",
        "labelling.pseudo_labels.enabled=true",
        "labelling.pseudo_labels.min_probability=0.2",  # the tiny chain's network is barely trained
    ],
    "superpixels+frontier": ["annotator=superpixels", "planner=frontier"],
    "uniform+mcts+fixed-prior": [
        "acquisition=uniform",
        "acquisition.prior_quantile=null",
        "planner=mcts",
        "planner.simulations=50",
    ],
}


@pytest.mark.parametrize("name", list(VARIANTS))
def test_variant_runs_end_to_end(name, tmp_path):
    params = compose_params(["experiment=tiny", "tracking.enabled=false", *VARIANTS[name]])
    run_chain(params, tmp_path, log=lambda _: None)
    # Labelled sets = the missions' images with their ground truth, curve rows = cumulative counts,
    # every row's metrics recomputed from its checkpoint.
    assert_chain_consistent(tmp_path, params)
    metrics = json.loads((tmp_path / "data/missions/mission_01/metrics.json").read_text())
    assert metrics["images"] >= 2
    if "ensemble" in name:
        assert len(load_checkpoint(tmp_path / "data/models/model_02/model.pt").members) == 2
    if "novelty" in name:
        assert metrics["novelty_database_images"] > 0
        assert (tmp_path / "data/missions/mission_01/maps/novelty.npy").exists()
    if "pseudo" in name:  # the tiny chain's map is confident enough for some pseudo labels
        assert ImageSet.load(tmp_path / "data/labelled/labelled_01").meta["cost"]["pseudo_pixels"] > 0
    if "stream" in name:
        assert metrics["stream_images"] > 0
    if name.startswith("uniform"):  # a constant layer; the fixed prior 0.1 at every decision
        assert metrics["mean_uncertainty_observed"] == pytest.approx(0.01)
        assert metrics["unobserved_prior_min"] == metrics["unobserved_prior_max"] == pytest.approx(0.1)
    elif name.startswith("random"):  # the 0.9-quantile of i.i.d. scores lies above their mean
        assert 0 < metrics["mean_uncertainty_observed"] < metrics["unobserved_prior_median"]
    if "no-prior" in name:
        assert not (tmp_path / "data/pictures/mission_01/prior.png").exists()
        # An empty start, T included: T counts only this mission's images, exactly where they were mapped.
        maps = tmp_path / "data/missions/mission_01/maps"
        assert metrics["earlier_images"] > 0
        np.testing.assert_array_equal(np.load(maps / "train_counts.npy"), np.load(maps / "hits.npy"))
    else:
        assert (tmp_path / "data/pictures/mission_01/prior.png").exists()


def test_human_labelling_through_the_chain(tmp_path):
    """The label stage stops with the list of missing labels, then continues once they exist."""
    import cv2

    from ippal.labelling.human import LabelsMissing
    from ippal.pipeline import label, mission, pretrain, tile_dataset
    from ippal.world.world import World

    params = compose_params(
        ["experiment=tiny", "tracking.enabled=false", "labelling.mode=human", "labelling.label_format=index"]
    )
    for step in (tile_dataset.run, pretrain.run):
        step(params, tmp_path)
    mission.run(params, tmp_path, 0)
    with pytest.raises(LabelsMissing, match="label files missing"):
        label.run(params, tmp_path, 0)
    folder = tmp_path / "labelling" / "mission_00"
    collected = ImageSet.load(tmp_path / "data/missions/mission_00/collected")
    from ippal.labelling.oracle import oracle_labels
    from ippal.uav.camera import Camera, CameraConfig

    truth = oracle_labels(
        collected, World.load(tmp_path / "data/world"), Camera(CameraConfig(altitude_m=16.0, resolution_px=(32, 32)))
    ).labels
    for i, lab in enumerate(truth):
        cv2.imwrite(str(folder / "labels" / f"{i:03d}.png"), lab)
    label.run(params, tmp_path, 0)
    labelled = ImageSet.load(tmp_path / "data/labelled/labelled_00", require_labels=True)
    assert (labelled.labels == truth).all() and labelled.records[0]["labelled_by"] == "human"


def test_a_fixed_evaluator_predicts_every_job_the_same_way(tmp_path):
    """With ``evaluation.inference`` set (the study presets), the test set is predicted by that predictor,
    whatever the acquisition's inference: the curve equals a deterministic recomputation, and evaluating
    again under another experiment inference (an acquisition grid's other cells) gives the same rows."""
    from omegaconf import OmegaConf

    from ippal.learning.inference import InferenceConfig
    from ippal.pipeline import evaluate
    from ippal.pipeline.common import evaluate_checkpoint

    params = compose_params(
        ["experiment=tiny", "tracking.enabled=false", "evaluation={inference: {method: deterministic}}"]
    )
    assert params.inference.method == "mc_dropout"  # the acquisition (BALD) needs MC dropout in missions
    run_chain(params, tmp_path, log=lambda _: None)
    rows = json.loads((tmp_path / "metrics/evaluation.json").read_text())["iterations"]
    test = ImageSet.load(tmp_path / "data/sets/test", require_labels=True)
    for row in rows:
        checkpoint = load_checkpoint(tmp_path / f"data/models/model_{row['iteration']:02d}/model.pt")
        expected = evaluate_checkpoint(checkpoint, test, InferenceConfig(method="deterministic"), 255)
        assert row["miou"] == pytest.approx(expected["miou"], abs=1e-9)  # JSON keeps 10 digits
    other = OmegaConf.merge(params, {"inference": {"method": "mc_dropout", "samples": 2}})
    evaluate.run(other, tmp_path)
    again = json.loads((tmp_path / "metrics/evaluation.json").read_text())["iterations"]
    assert [r["miou"] for r in again] == [r["miou"] for r in rows]
    assert [r["ece"] for r in again] == [r["ece"] for r in rows]
