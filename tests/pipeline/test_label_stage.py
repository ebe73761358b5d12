"""The label stage's cost bookkeeping: set totals and the MLflow metrics derived from them."""

from __future__ import annotations

import pytest

from ippal.pipeline.label import _mlflow_metrics, set_cost


def test_set_cost_sums_records_and_is_none_where_an_image_has_no_value():
    records = [
        {"human_pixels": 26, "clicks": 26, "pseudo_pixels": 200, "pseudo_correct": 180},
        {"human_pixels": 26, "clicks": 2, "pseudo_pixels": 0, "pseudo_correct": 0},
    ]
    assert set_cost(records) == {
        "images": 2,
        "human_pixels": 52,
        "clicks": 28,
        "pseudo_pixels": 200,
        "pseudo_correct": 180,
    }
    dense = [{"human_pixels": 4096, "clicks": None, "pseudo_pixels": 0, "pseudo_correct": 0}]
    assert set_cost(dense)["clicks"] is None and set_cost(dense)["human_pixels"] == 4096
    older = [{"pose": [0, 0, 16]}, *records]  # an image labelled before costs were recorded
    assert set_cost(older) == {
        "images": 3,
        "human_pixels": None,
        "clicks": None,
        "pseudo_pixels": None,
        "pseudo_correct": None,
    }
    assert set_cost([]) == {"images": 0, "human_pixels": 0, "clicks": 0, "pseudo_pixels": 0, "pseudo_correct": 0}


def test_mlflow_metrics_give_new_and_cumulative_costs_and_pseudo_accuracy():
    new = {"images": 2, "human_pixels": 52, "clicks": None, "pseudo_pixels": 200, "pseudo_correct": 150}
    total = {"images": 5, "human_pixels": 130, "clicks": None, "pseudo_pixels": 0, "pseudo_correct": 0}
    metrics = _mlflow_metrics(new, total)
    assert metrics["new_images"] == 2 and metrics["labelled_images"] == 5
    assert metrics["cost/new_human_pixels"] == 52 and metrics["cost/human_pixels"] == 130
    assert metrics["cost/new_pseudo_accuracy"] == pytest.approx(0.75)
    assert "cost/pseudo_accuracy" not in metrics  # no pseudo labels in the set: no accuracy
    assert "cost/clicks" not in metrics and "cost/new_clicks" not in metrics  # dense labels: no clicks


def test_predictions_that_do_not_match_the_collected_images_are_refused(tmp_path):
    """A mission folder whose kept predictions miss an image: a clear error naming the folder, nothing written."""
    import numpy as np

    from ippal.core.errors import DataError
    from ippal.mission.predictions import MissionPredictions
    from ippal.pipeline import label
    from tests.conftest import compose_params
    from tests.labelling.labelstudio_toys import make_mission
    from tests.labelling.test_labelstudio import CLASSES

    collected, _ = make_mission(tmp_path, CLASSES)
    n, h, w = len(collected) - 1, *collected.image_size
    zeros = np.zeros((n, h, w), np.float32)
    MissionPredictions(zeros.astype(np.uint8), zeros, zeros, CLASSES.num_classes, "bald").write_into(
        tmp_path / "data/missions/mission_00/predictions"
    )
    params = compose_params(["experiment=tiny", "tracking.enabled=false", "annotator=uncertainty"])
    with pytest.raises(DataError, match=r"mission_00/predictions: 2 kept predictions for 3 collected images"):
        label.run(params, tmp_path, 0)
    assert not (tmp_path / "data/labelled/labelled_00").exists()
