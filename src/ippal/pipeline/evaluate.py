"""Step ``evaluate``: every iteration's model on the test set; the active-learning curve.

Outputs (small, kept in git for ``dvc metrics show`` / ``dvc exp show`` / ``dvc plots show``):

* ``metrics/summary.json``: final and pre-trained test metrics, labelled images, area under the curve;
* ``metrics/evaluation.json``: every iteration with per-class IoU and F1;
* ``plots/active_learning.csv`` and ``plots/active_learning.png``: mIoU, accuracy, F1 and ECE
  against the number of labelled images; ``plots/per_class_iou.csv``.

The test set is predicted with ``evaluation.inference`` (null: the experiment's ``inference``).
"""

from __future__ import annotations

import csv
import io
import logging
import math
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from ippal.config.params import section, typed_section
from ippal.config.schema import check
from ippal.core.atomic import atomic_write_bytes, atomic_write_text
from ippal.core.imageset import ImageSet
from ippal.core.jsonio import write_json
from ippal.core.seeding import derive_seed
from ippal.learning.inference import InferenceConfig
from ippal.learning.models import load_checkpoint
from ippal.pipeline.common import evaluate_checkpoint, inference_config, network_spec, set_threads
from ippal.pipeline.layout import Layout
from ippal.report.curves import area_under_curve, curve_figure_png
from ippal.tracking.runs import tracked_step

logger = logging.getLogger(__name__)

CURVE_KEYS = ("miou", "accuracy", "f1", "ece")


@dataclass(frozen=True)
class EvaluationConfig:
    """The ``evaluation`` section."""

    inference: InferenceConfig | None = None
    """How the test set is predicted: null means the experiment's ``inference``; or e.g.
    ``{method: deterministic}``."""
    ece_bins: int = 20
    """Confidence bins of the expected calibration error."""

    def __post_init__(self) -> None:
        check(self.ece_bins >= 2, self, "ece_bins", "at least 2 bins")


def run(params: DictConfig, root: Path) -> dict:
    set_threads()
    layout = Layout(root)
    cfg = typed_section(params, "evaluation", EvaluationConfig, required=False)
    inference = cfg.inference or inference_config(params)
    num_missions = int(section(params, "num_missions"))
    test = ImageSet.load(layout.set("test"), require_labels=True)
    classes = test.meta["classes"]["names"]
    ignore = int(test.meta["classes"].get("ignore_index", 255))
    spec = network_spec(params)
    rows = []
    for k in range(num_missions + 1):
        checkpoint = load_checkpoint(layout.model(k) / "model.pt", spec, classes)
        seed = derive_seed(int(section(params, "seed")), "evaluate", k)
        metrics = evaluate_checkpoint(checkpoint, test, inference, ignore, cfg.ece_bins, seed=seed)
        labelled = 0 if k == 0 else int(checkpoint.meta["train_images"])
        rows.append({"iteration": k, "labelled_images": labelled, **metrics})
        logger.info(
            f"evaluate model {k:2d} ({labelled:4d} labelled images): mIoU {metrics['miou']:.3f}  "
            f"accuracy {metrics['accuracy']:.3f}  F1 {metrics['f1']:.3f}  ECE {metrics['ece']:.3f}"
        )
    x = [r["labelled_images"] for r in rows]
    summary = {
        "final": {k: rows[-1][k] for k in CURVE_KEYS},
        "pretrained": {k: rows[0][k] for k in CURVE_KEYS},
        "labelled_images": rows[-1]["labelled_images"],
        "auc": {k: area_under_curve(x, [r[k] for r in rows]) for k in CURVE_KEYS},
        "test_images": len(test),
        "inference": inference.method,
    }
    layout.metrics.mkdir(parents=True, exist_ok=True)
    layout.plots.mkdir(parents=True, exist_ok=True)
    write_json(layout.metrics / "summary.json", summary)
    write_json(layout.metrics / "evaluation.json", {"inference": inference.method, "iterations": rows})
    atomic_write_text(
        layout.plots / "active_learning.csv",
        _csv(
            ["iteration", "labelled_images", *CURVE_KEYS],
            [[r[k] for k in ("iteration", "labelled_images", *CURVE_KEYS)] for r in rows],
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
    png = curve_figure_png({title: rows}, f"active learning: {title}")
    atomic_write_bytes(layout.plots / "active_learning.png", png)
    with tracked_step(params, root, "evaluate") as (tracker, run_handle):
        if run_handle is not None:
            parent = tracker.parent()
            for r in rows:
                metrics = {f"test/{k}": r[k] for k in CURVE_KEYS}
                metrics.update({f"test/iou/{c}": v for c, v in r["per_class_iou"].items()})
                parent.log_metrics(metrics, step=r["labelled_images"])
                run_handle.log_metrics(metrics, step=r["labelled_images"])
            parent.log_metrics({f"final/{k}": v for k, v in summary["final"].items()})
            parent.log_metrics({f"auc/{k}": v for k, v in summary["auc"].items()})
            for path in (
                layout.plots / "active_learning.png",
                layout.metrics / "summary.json",
                layout.metrics / "evaluation.json",
            ):
                parent.log_artifact(path, "results")
            for k in range(num_missions):
                pictures = layout.mission_pictures(k)
                if pictures.is_dir():
                    parent.log_artifacts(pictures, f"missions/mission_{k:02d}")
    return summary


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
