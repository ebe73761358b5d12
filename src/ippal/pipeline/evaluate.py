"""Step ``evaluate``: every iteration's model on the test set; the active-learning curve.

Outputs (small, kept in git for ``dvc metrics show`` / ``dvc exp show`` / ``dvc plots show``):

* ``metrics/summary.json``: final and pre-trained test metrics, labelled images, area under the curve,
  the final label cost (``labelled_pixels``: human pixels, ``clicks``, ``pseudo_pixels``,
  ``pseudo_accuracy``) and the area under the curve over labelled pixels (``auc_pixels``; null where a
  model's label cost is not recorded), and the mean over missions of the acquisition score's signal
  (``signal.test_auroc``, ...);
* ``metrics/evaluation.json``: every iteration with per-class IoU and F1, its label cost (the fields
  above, from ``checkpoint.meta["label_cost"]``: :mod:`ippal.pipeline.label_cost`; 0 for the pre-trained
  network, null where not recorded), and ``signal``: what mission k (flown with model k) measured of its
  acquisition score (:mod:`ippal.acquisition.signal`; null for the last model, which flies no mission);
* ``plots/active_learning.csv`` and ``plots/active_learning.png``: mIoU, accuracy, F1 and ECE
  against the label cost (the CSV has both labelled images and labelled pixels; the PNG's x axis is
  ``evaluation.cost_axis``); ``plots/per_class_iou.csv`` and ``.png``: IoU per class.
  The PNGs are what ``dvc plots show`` draws (they render offline, unlike DVC's Vega plots).

The test set is predicted with ``evaluation.inference`` (null: the experiment's ``inference``).

MLflow: the parent run gets the test metrics per number of labelled images (``test/miou``, ...), the
label cost at the same steps (``cost/human_pixels``, ``cost/pseudo_pixels``, ``cost/pseudo_accuracy``,
where recorded), with ``evaluation.cost_axis: pixels`` the test metrics again per human pixel
(``test_by_pixels/miou``, ...), the final ones (``final/miou``, ...), the area under the curves
(``auc/miou``, ...; ``auc_pixels/miou``, ... where recorded), the mean signal (``signal/test_auroc``,
...), the curve and the results files,
and is ended FINISHED. ``data/tracking/evaluate.json`` (git-ignored, not in DVC's cache) records
that this working copy's MLflow got them: a fresh clone lacks it, so ``dvc repro`` runs ``evaluate``
there even though ``metrics/`` and ``plots/`` come from git, and the parent gets its results.
"""

from __future__ import annotations

import csv
import io
import logging
import math
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from ippal.config.params import section, typed_section
from ippal.core.atomic import atomic_write_bytes, atomic_write_text
from ippal.core.errors import ConfigError
from ippal.core.imageset import ImageSet
from ippal.core.jsonio import read_json, write_json
from ippal.core.seeding import derive_seed
from ippal.learning.models import load_checkpoint
from ippal.pipeline.common import evaluate_checkpoint, inference_config, network_spec, set_threads
from ippal.pipeline.evaluation_config import EvaluationConfig
from ippal.pipeline.label_cost import ROW_KEYS, checked_cost, row_fields
from ippal.pipeline.layout import Layout
from ippal.report.curves import area_under_curve, curve_figure_png, per_class_figure_png
from ippal.tracking.runs import RunHandle, Tracker, experiment_key, tracked_step, tracker_for

logger = logging.getLogger(__name__)

CURVE_KEYS = ("miou", "accuracy", "f1", "ece")

COST_X = {"images": "labelled_images", "pixels": "labelled_pixels"}
"""``evaluation.cost_axis`` -> the evaluation row key on the x axis of the curves."""


def run(params: DictConfig, root: Path) -> dict:
    set_threads()
    layout = Layout(root)
    cfg = typed_section(params, "evaluation", EvaluationConfig, required=False)
    tracker = tracker_for(params, root)  # an unreachable tracking server stops the stage before the work
    inference = cfg.inference or inference_config(params)
    num_missions = int(section(params, "num_missions"))
    test = ImageSet.load(layout.set("test"), require_labels=True)
    classes = test.meta["classes"]["names"]
    ignore = int(test.meta["classes"].get("ignore_index", 255))
    spec = network_spec(params)
    rows = []
    for k in range(num_missions + 1):
        checkpoint = load_checkpoint(layout.model(k) / "model.pt", spec, classes)
        cost = label_cost_row(checkpoint.meta, k, layout.model(k) / "model.pt")
        if cfg.cost_axis == "pixels" and cost["labelled_pixels"] is None:  # before predicting the rest
            raise ConfigError(
                "evaluation.cost_axis",
                cfg.cost_axis,
                f"models trained on labelled sets that record their label cost; {layout.model(k) / 'model.pt'} "
                "records none (its labelled set was written before label costs were recorded: re-run label@i and "
                "retrain@i, or set evaluation.cost_axis=images)",
            )
        seed = derive_seed(int(section(params, "seed")), "evaluate", k)
        metrics = evaluate_checkpoint(checkpoint, test, inference, ignore, cfg.ece_bins, seed=seed)
        labelled = 0 if k == 0 else int(checkpoint.meta["train_images"])
        signal = mission_signal(layout, k) if k < num_missions else None
        rows.append({"iteration": k, "labelled_images": labelled, **cost, **metrics, "signal": signal})
        logger.info(
            f"evaluate model {k:2d} ({labelled:4d} labelled images): mIoU {metrics['miou']:.3f}  "
            f"accuracy {metrics['accuracy']:.3f}  F1 {metrics['f1']:.3f}  ECE {metrics['ece']:.3f}"
        )
    x = [r["labelled_images"] for r in rows]
    summary = {
        "final": {k: rows[-1][k] for k in CURVE_KEYS},
        "pretrained": {k: rows[0][k] for k in CURVE_KEYS},
        "labelled_images": rows[-1]["labelled_images"],
        **{k: rows[-1][k] for k in ROW_KEYS},
        "auc": {k: area_under_curve(x, [r[k] for r in rows]) for k in CURVE_KEYS},
        "auc_pixels": auc_over_pixels(rows),
        "test_images": len(test),
        "inference": inference.method,
        "signal": signal_summary([r["signal"] for r in rows]),
    }
    layout.metrics.mkdir(parents=True, exist_ok=True)
    layout.plots.mkdir(parents=True, exist_ok=True)
    write_json(layout.metrics / "summary.json", summary)
    write_json(layout.metrics / "evaluation.json", {"inference": inference.method, "iterations": rows})
    atomic_write_text(
        layout.plots / "active_learning.csv",
        _csv(
            ["iteration", "labelled_images", "labelled_pixels", *CURVE_KEYS],
            [[r[k] for k in ("iteration", "labelled_images", "labelled_pixels", *CURVE_KEYS)] for r in rows],
        ),
    )
    atomic_write_text(
        layout.plots / "per_class_iou.csv",
        _csv(
            ["iteration", "labelled_images", *classes],
            [[r["iteration"], r["labelled_images"], *(r["per_class_iou"][c] for c in classes)] for r in rows],
        ),
    )
    title = _title(params)
    x_key = COST_X[cfg.cost_axis]
    png = curve_figure_png({title: rows}, f"active learning: {title}", x_key=x_key)
    atomic_write_bytes(layout.plots / "active_learning.png", png)
    atomic_write_bytes(
        layout.plots / "per_class_iou.png", per_class_figure_png(rows, classes, f"test IoU: {title}", x_key=x_key)
    )
    with tracked_step(params, root, "evaluate", tracker=tracker) as (tracker, run_handle):
        if tracker is not None and run_handle is not None:
            log_results(tracker, run_handle, rows, summary, layout, num_missions, by_pixels=cfg.cost_axis == "pixels")
    if tracker is not None:
        tracker.end_parent("FINISHED")
        logger.info("MLflow: parent run %s, in `mlflow ui`: %s", tracker.parent_id, tracker.link())
    write_json(layout.tracking / "evaluate.json", tracking_record(params, tracker is not None))
    return summary


def label_cost_row(meta: dict, iteration: int, source: Path) -> dict[str, float | int | None]:
    """The label-cost fields of model ``iteration``'s row from its checkpoint ``meta`` (``label_cost``).

    Model 0 (pre-trained) used no collected label: zeros. A checkpoint without ``label_cost`` (trained
    before label costs were recorded) or with None: every field None (not recorded).
    """
    if iteration == 0:
        return row_fields(None, pretrained=True)
    return row_fields(checked_cost(meta.get("label_cost"), source))


def auc_over_pixels(rows: list[dict]) -> dict[str, float] | None:
    """Area under each curve over labelled (human) pixels, divided by their range; None if a row lacks them."""
    pixels = [r["labelled_pixels"] for r in rows]
    if any(p is None for p in pixels):
        return None
    return {k: area_under_curve(pixels, [r[k] for r in rows]) for k in CURVE_KEYS}


SIGNAL_KEYS = ("auroc", "ece", "error_rate")


def mission_signal(layout: Layout, iteration: int) -> dict | None:
    """The ``signal`` of mission ``iteration``'s metrics.json (flown with model ``iteration``); None if absent."""
    return read_json(layout.mission(iteration) / "metrics.json").get("signal")


def signal_summary(signals: list[dict | None]) -> dict[str, float | int]:
    """Means over the missions that measured it: ``test_auroc``, ``collected_auroc``, ``test_ece``, ...

    Undefined values (null: no misclassified or no correct pixel) are left out of a mean; a mean over
    nothing is NaN (null in JSON).
    """
    out: dict[str, float | int] = {"missions": sum(s is not None for s in signals)}
    for part in ("test", "collected"):
        for key in SIGNAL_KEYS:
            values = [s[part][key] for s in signals if s is not None and s.get(part) and s[part][key] is not None]
            out[f"{part}_{key}"] = sum(values) / len(values) if values else math.nan
    return out


def tracking_record(params: DictConfig, logged: bool) -> dict:
    """What ``data/tracking/evaluate.json`` says: the results of this configuration reached MLflow.

    Deterministic (no run ids, paths or times), so that ``dvc.lock`` stays the same in every clone.
    """
    return {
        "mlflow": "logged" if logged else "tracking disabled",
        "experiment": OmegaConf.select(params, "tracking.experiment", default=None),
        "experiment_key": experiment_key(params),
    }


COST_METRICS = (("human_pixels", "labelled_pixels"), ("pseudo_pixels", "pseudo_pixels"), ("pseudo_accuracy", None))
"""MLflow ``cost/<name>`` -> the evaluation row key (None: the same name)."""


def log_results(
    tracker: Tracker,
    run_handle: RunHandle,
    rows: list[dict],
    summary: dict,
    layout: Layout,
    num_missions: int,
    by_pixels: bool = False,
) -> None:
    """The test metrics into the evaluate run and the parent (without repeating points it has); also used
    for a job copied from another study (:mod:`ippal.pipeline.reuse`), with ``run_handle`` its ``copied`` run.

    Per row at step = labelled images: ``test/...`` and the recorded label cost (``cost/...``); with
    ``by_pixels`` also ``test_by_pixels/...`` at step = human pixels. Results written before label costs
    were recorded (a copied job of an earlier study: no ``labelled_pixels`` in its rows, no ``auc_pixels``
    in its summary) log no cost, as a row whose cost is None.
    """
    parent = tracker.parent()
    per_step: list[tuple[int, dict[str, float]]] = []
    for r in rows:
        metrics = {f"test/{k}": r[k] for k in CURVE_KEYS}
        metrics.update({f"test/iou/{c}": v for c, v in r["per_class_iou"].items()})
        costs = {f"cost/{name}": r.get(key or name) for name, key in COST_METRICS}
        costs = {k: v for k, v in costs.items() if v is not None}
        per_step.append((r["labelled_images"], {**metrics, **costs}))
        run_handle.log_metrics({**metrics, **costs}, step=r["labelled_images"])
        if by_pixels and r.get("labelled_pixels") is not None:
            by = {f"test_by_pixels/{k}": r[k] for k in CURVE_KEYS}
            per_step.append((int(r["labelled_pixels"]), by))
            run_handle.log_metrics(by, step=int(r["labelled_pixels"]))
    per_step.append((0, {f"final/{k}": v for k, v in summary["final"].items()}))
    final_cost = {f"final/{name}": summary.get(key or name) for name, key in COST_METRICS}
    per_step.append((0, {k: v for k, v in final_cost.items() if v is not None}))
    per_step.append((0, {f"auc/{k}": v for k, v in summary["auc"].items()}))
    if summary.get("auc_pixels") is not None:
        per_step.append((0, {f"auc_pixels/{k}": v for k, v in summary["auc_pixels"].items()}))
    per_step.append(
        (0, {f"signal/{k}": v for k, v in summary["signal"].items() if k != "missions" and math.isfinite(v)})
    )
    # A re-run of evaluate into the same parent (data/ deleted, say) must not double every point.
    keys = {k for _, metrics in per_step for k in metrics}
    seen = {(k, m.step, m.value) for k in keys for m in tracker.client.get_metric_history(parent.run_id, k)}
    for step, metrics in per_step:
        fresh = {k: v for k, v in metrics.items() if (k, step, float(v)) not in seen}
        parent.log_metrics(fresh, step=step)
    for path in (
        layout.plots / "active_learning.png",
        layout.plots / "per_class_iou.png",
        layout.metrics / "summary.json",
        layout.metrics / "evaluation.json",
    ):
        parent.log_artifact(path, "results")
    for k in range(num_missions):
        pictures = layout.mission_pictures(k)
        if pictures.is_dir():
            parent.log_artifacts(pictures, f"missions/mission_{k:02d}")


def _title(params: DictConfig) -> str:
    def pick(key: str) -> str:
        value = OmegaConf.select(params, key, default=None)
        return "-" if value is None else str(value)

    return f"{pick('planner.name')} / {pick('acquisition.name')} / {pick('dataset.name')} / seed {pick('seed')}"


def _csv(header: list[str], rows: list[list]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow(
            [
                "" if isinstance(v, float) and math.isnan(v) else (round(v, 6) if isinstance(v, float) else v)
                for v in row
            ]
        )
    return buffer.getvalue()
