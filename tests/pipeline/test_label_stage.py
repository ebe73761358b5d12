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
