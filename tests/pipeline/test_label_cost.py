"""Label cost from the labelled set through retrain (checkpoint meta) to evaluate, its plots and MLflow.

A tiny project: the tiny data set, untrained checkpoints with hand-written ``label_cost`` meta (what
``retrain@i`` writes), so evaluate's cost fields, the AUC over pixels and the MLflow steps can be
checked against values worked out by hand from the rows.
"""

from __future__ import annotations

import csv
import math

import pytest
from mlflow.tracking import MlflowClient

from ippal.core.errors import ConfigError, DataError
from ippal.core.imageset import ImageSet
from ippal.core.jsonio import read_json, write_json
from ippal.learning.models import load_checkpoint, new_checkpoint
from ippal.pipeline import evaluate, retrain, tile_dataset
from ippal.pipeline.common import network_spec
from ippal.pipeline.label_cost import checked_cost, row_fields
from ippal.pipeline.layout import Layout
from tests.conftest import TINY_DATASET, TINY_TRAINING, compose_params, tracking_overrides

COSTS = [
    None,  # model 0: pre-trained
    {"images": 3, "human_pixels": 300, "clicks": 30, "pseudo_pixels": 40, "pseudo_correct": 30},
    {"images": 6, "human_pixels": 900, "clicks": 90, "pseudo_pixels": 0, "pseudo_correct": 0},
]
"""The label cost of the set each model was trained on (model k after k missions)."""


def _project(root, overrides=(), costs=COSTS):
    """Data set, untrained models 0-2 with ``label_cost`` meta, missions without a signal; the params."""
    params = compose_params([*TINY_DATASET, *TINY_TRAINING, "num_missions=2", *overrides])
    tile_dataset.run(params, root)
    layout = Layout(root)
    classes = params.dataset.classes
    for k, cost in enumerate(costs):
        checkpoint = new_checkpoint(network_spec(params), classes, seed=k)
        checkpoint.meta.update({"train_images": 24 if k == 0 else 3 * k})
        if k > 0 and cost != "absent":
            checkpoint.meta["label_cost"] = cost
        layout.model(k).mkdir(parents=True)
        checkpoint.save(layout.model(k) / "model.pt")
    for k in range(2):
        write_json(layout.mission(k) / "metrics.json", {"signal": None})
    return params


@pytest.fixture(scope="module")
def by_pixels(tmp_path_factory):
    root = tmp_path_factory.mktemp("job")
    params = _project(root, ["evaluation.cost_axis=pixels", *tracking_overrides(root)])
    drawn, draw = [], evaluate.curve_figure_png
    evaluate.curve_figure_png = lambda series, title, **kw: drawn.append((series, kw)) or draw(series, title, **kw)
    try:
        summary = evaluate.run(params, root)
    finally:
        evaluate.curve_figure_png = draw
    return root, summary, drawn


def test_rows_and_summary_carry_the_label_cost(by_pixels):
    root, summary, _ = by_pixels
    rows = read_json(root / "metrics" / "evaluation.json")["iterations"]
    assert [r["labelled_images"] for r in rows] == [0, 3, 6]
    assert [r["labelled_pixels"] for r in rows] == [0, 300, 900]
    assert [r["clicks"] for r in rows] == [0, 30, 90]
    assert [r["pseudo_pixels"] for r in rows] == [0, 40, 0]
    # 30 of 40 pseudo pixels correct; none in model 2's set and none for the pre-trained network: undefined.
    assert [r["pseudo_accuracy"] for r in rows] == [None, 0.75, None]
    m = [r["miou"] for r in rows]
    assert summary["labelled_pixels"] == 900 and summary["clicks"] == 90 and summary["pseudo_pixels"] == 0
    # Trapezoids over 0 -> 300 -> 900 pixels, divided by the range.
    auc = ((m[0] + m[1]) / 2 * 300 + (m[1] + m[2]) / 2 * 600) / 900
    assert summary["auc_pixels"]["miou"] == pytest.approx(auc)
    images_auc = ((m[0] + m[1]) / 2 * 3 + (m[1] + m[2]) / 2 * 3) / 6  # the image AUC stays over images
    assert summary["auc"]["miou"] == pytest.approx(images_auc)
    assert read_json(root / "metrics" / "summary.json")["auc_pixels"]["miou"] == pytest.approx(auc)


def test_the_csv_keeps_both_axes_and_the_png_uses_pixels(by_pixels):
    root, _, drawn = by_pixels
    ((series, kw),) = drawn
    assert kw["x_key"] == "labelled_pixels" and [r["labelled_pixels"] for r in next(iter(series.values()))] == [
        0,
        300,
        900,
    ]
    with open(root / "plots" / "active_learning.csv") as f:
        table = list(csv.DictReader(f))
    assert [(r["labelled_images"], r["labelled_pixels"]) for r in table] == [("0", "0"), ("3", "300"), ("6", "900")]
    assert (root / "plots" / "active_learning.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_mlflow_gets_test_metrics_by_images_and_by_pixels_and_the_cost(by_pixels):
    root, summary, _ = by_pixels
    client = MlflowClient(f"sqlite:///{root / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("test").experiment_id])
    (parent,) = [r for r in runs if r.data.tags.get("ippal.step") == "experiment"]

    def history(key):
        return sorted((m.step, m.value) for m in client.get_metric_history(parent.info.run_id, key))

    rows = read_json(root / "metrics" / "evaluation.json")["iterations"]
    assert [s for s, _ in history("test/miou")] == [0, 3, 6]
    by_pixels = history("test_by_pixels/miou")
    assert [s for s, _ in by_pixels] == [0, 300, 900]  # step = human pixels
    assert [v for _, v in by_pixels] == pytest.approx([r["miou"] for r in rows])
    assert history("cost/human_pixels") == [(0, 0.0), (3, 300.0), (6, 900.0)]
    assert history("cost/pseudo_pixels") == [(0, 0.0), (3, 40.0), (6, 0.0)]
    assert history("cost/pseudo_accuracy") == [(3, 0.75)]  # only where defined
    ((step, auc),) = history("auc_pixels/miou")
    assert step == 0 and auc == pytest.approx(summary["auc_pixels"]["miou"])
    assert history("final/human_pixels") == [(0, 900.0)]


def test_costs_not_recorded_stay_null_and_pixels_need_them(tmp_path):
    params = _project(tmp_path, ["tracking.enabled=false"], costs=[None, "absent", None])
    summary = evaluate.run(params, tmp_path)
    rows = read_json(tmp_path / "metrics" / "evaluation.json")["iterations"]
    assert [r["labelled_pixels"] for r in rows] == [0, None, None]  # never guessed from the images
    assert [r["pseudo_pixels"] for r in rows] == [0, None, None] and rows[1]["clicks"] is None
    assert summary["auc_pixels"] is None and summary["labelled_pixels"] is None
    assert math.isfinite(summary["auc"]["miou"])  # the image AUC is still there
    with open(tmp_path / "plots" / "active_learning.csv") as f:
        assert [r["labelled_pixels"] for r in csv.DictReader(f)] == ["0", "", ""]
    pixels = compose_params([*TINY_DATASET, *TINY_TRAINING, "num_missions=2", "evaluation.cost_axis=pixels"])
    with pytest.raises(ConfigError) as caught:
        evaluate.run(pixels, tmp_path)
    assert caught.value.key == "evaluation.cost_axis" and "model_01/model.pt records none" in str(caught.value)


def test_the_cost_axis_setting_is_checked():
    with pytest.raises(ConfigError, match=r"evaluation.cost_axis' = 'clicks': expected one of \['images', 'pixels'\]"):
        compose_params(["evaluation.cost_axis=clicks"])


def test_checked_cost_and_row_fields():
    assert checked_cost(None, "x") is None
    assert checked_cost({"images": 2, "human_pixels": 10}, "x") == {
        "images": 2,
        "human_pixels": 10,
        "clicks": None,
        "pseudo_pixels": None,
        "pseudo_correct": None,
    }
    with pytest.raises(DataError, match=r"m.json: label cost 'human_pixels' must be an integer >= 0 or null, got -1"):
        checked_cost({"human_pixels": -1}, "m.json")
    with pytest.raises(DataError, match="'pseudo_correct' \\(5\\) exceeds 'pseudo_pixels' \\(4\\)"):
        checked_cost({"pseudo_pixels": 4, "pseudo_correct": 5}, "m.json")
    with pytest.raises(DataError, match="must be a mapping"):
        checked_cost([1, 2], "m.json")
    assert row_fields({"human_pixels": 7, "clicks": None, "pseudo_pixels": 8, "pseudo_correct": None}) == {
        "labelled_pixels": 7,
        "clicks": None,
        "pseudo_pixels": 8,
        "pseudo_accuracy": None,
    }


def test_retrain_copies_the_sets_cost_into_the_checkpoint(tmp_path):
    params = compose_params([*TINY_DATASET, *TINY_TRAINING, "num_missions=2", "tracking.enabled=false"])
    tile_dataset.run(params, tmp_path)
    layout = Layout(tmp_path)
    new_checkpoint(network_spec(params), params.dataset.classes, seed=0).save(_mkdir(layout.model(0)) / "model.pt")
    labelled = ImageSet.load(layout.set("test")).subset([0, 1, 2])
    cost = {"images": 3, "human_pixels": 120, "clicks": 12, "pseudo_pixels": 50, "pseudo_correct": 45}
    labelled.meta["cost"] = cost
    labelled.save(layout.labelled(0))
    retrain.run(params, tmp_path, 0)
    checkpoint = load_checkpoint(layout.model(1) / "model.pt")
    assert checkpoint.meta["label_cost"] == cost and checkpoint.meta["train_images"] == 3
    labelled.meta["cost"] = {**cost, "clicks": "many"}  # a malformed cost stops before training, naming the file
    labelled.save(layout.labelled(1))
    with pytest.raises(DataError, match=r"labelled_01/manifest.json: label cost 'clicks' must be an integer"):
        retrain.run(params, tmp_path, 1)


def _mkdir(path):
    path.mkdir(parents=True, exist_ok=True)
    return path
