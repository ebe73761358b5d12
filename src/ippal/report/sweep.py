"""Comparison report of a finished sweep: curves per planner (mean +- std over seeds), area under the
curve, and the labelled images each planner needs to reach the coverage baseline's final mIoU.

Reads the job folders (``params.yaml`` and ``metrics/evaluation.json`` of each), writes
``report.md``, ``report.png`` and ``report.json`` into the sweep folder (all render offline) and logs
them to MLflow as a ``report`` run of the study's experiment.

    python -m ippal.report.sweep sweeps/study
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from ippal.core.atomic import atomic_write_bytes, atomic_write_text
from ippal.core.errors import DataError, IppalError
from ippal.core.jsonio import write_json
from ippal.core.logs import configure_logging
from ippal.report.curves import area_under_curve, curve_figure_png, images_to_reach

logger = logging.getLogger("ippal.report.sweep")  # not __name__: run as __main__, it would not be under "ippal"

KEYS = ("miou", "accuracy", "f1", "ece")


@dataclass
class Job:
    folder: Path
    planner: str
    acquisition: str
    dataset: str
    seed: int
    rows: list[dict]

    @property
    def group(self) -> str:
        return f"{self.planner} / {self.acquisition}" + (f" / {self.dataset}" if self.dataset != "synthetic" else "")


def collect(sweep_dir: Path) -> list[Job]:
    jobs = []
    for evaluation in sorted(sweep_dir.glob("**/metrics/evaluation.json")):
        folder = evaluation.parent.parent
        params_file = folder / "params.yaml"
        if not params_file.exists():
            continue
        params = OmegaConf.load(params_file)
        rows = json.loads(evaluation.read_text())["iterations"]
        jobs.append(
            Job(
                folder,
                str(OmegaConf.select(params, "planner.name", default="?")),
                str(OmegaConf.select(params, "acquisition.name", default="?")),
                str(OmegaConf.select(params, "dataset.name", default="?")),
                int(OmegaConf.select(params, "seed", default=0)),
                rows,
            )
        )
    return jobs


def summarise(jobs: list[Job]) -> dict:
    groups: dict[str, list[Job]] = defaultdict(list)
    for job in jobs:
        groups[job.group].append(job)
    summary: dict = {"groups": {}}
    for name, members in sorted(groups.items()):
        n = min(len(j.rows) for j in members)
        mean_rows, std_rows = [], []
        for k in range(n):
            x = [j.rows[k]["labelled_images"] for j in members]
            mean_rows.append(
                {
                    "labelled_images": float(np.mean(x)),
                    **{m: float(np.nanmean([j.rows[k][m] for j in members])) for m in KEYS},
                }
            )
            std_rows.append(
                {
                    "labelled_images": float(np.std(x)),
                    **{m: float(np.nanstd([j.rows[k][m] for j in members])) for m in KEYS},
                }
            )
        aucs = [area_under_curve([r["labelled_images"] for r in j.rows], [r["miou"] for r in j.rows]) for j in members]
        finals = [j.rows[-1]["miou"] for j in members]
        summary["groups"][name] = {
            "planner": members[0].planner,
            "acquisition": members[0].acquisition,
            "dataset": members[0].dataset,
            "seeds": sorted(j.seed for j in members),
            "mean": mean_rows,
            "std": std_rows,
            "auc_miou": [float(np.mean(aucs)), float(np.std(aucs))],
            "final_miou": [float(np.mean(finals)), float(np.std(finals))],
            "final_labelled": float(np.mean([j.rows[-1]["labelled_images"] for j in members])),
        }
    baselines = {(g["acquisition"], g["dataset"]): g for g in summary["groups"].values() if g["planner"] == "coverage"}
    for name, g in summary["groups"].items():
        base = baselines.get((g["acquisition"], g["dataset"]))
        if base is None:
            g["to_reach_coverage"] = None
            continue
        target = base["final_miou"][0]
        reached = [
            images_to_reach([r["labelled_images"] for r in j.rows], [r["miou"] for r in j.rows], target)
            for j in groups[name]
        ]
        hits = [r for r in reached if r is not None]
        g["to_reach_coverage"] = {
            "target_miou": target,
            "reached": f"{len(hits)}/{len(reached)}",
            "mean_images": float(np.mean(hits)) if hits else None,
        }
    return summary


def markdown(summary: dict, title: str) -> str:
    lines = [
        f"# {title}",
        "",
        "Area under the mIoU curve (mean level over the labelled-image range), final mIoU, and labelled",
        "images needed to reach the coverage baseline's final mIoU (mean over the seeds that reach it).",
        "",
        "| planner / acquisition | seeds | AUC mIoU | final mIoU | labelled images (final) "
        "| images to reach coverage |",
        "|---|---|---|---|---|---|",
    ]
    for name, g in sorted(summary["groups"].items(), key=lambda kv: -kv[1]["auc_miou"][0]):
        reach = g.get("to_reach_coverage")
        if reach is None:
            reach_text = "n/a (no coverage run)"
        elif reach["mean_images"] is None:
            reach_text = f"not reached ({reach['reached']})"
        else:
            reach_text = f"{reach['mean_images']:.0f} ({reach['reached']} seeds)"
        lines.append(
            f"| {name} | {len(g['seeds'])} | {g['auc_miou'][0]:.3f} ± {g['auc_miou'][1]:.3f} | "
            f"{g['final_miou'][0]:.3f} ± {g['final_miou'][1]:.3f} | {g['final_labelled']:.0f} | {reach_text} |"
        )
    lines += ["", "![curves](report.png)", "", "Per iteration (mean over seeds):", ""]
    for name, g in sorted(summary["groups"].items()):
        lines.append(f"- **{name}**: " + ", ".join(f"{r['labelled_images']:.0f} → {r['miou']:.3f}" for r in g["mean"]))
    return "\n".join(lines) + "\n"


def write_report(sweep_dir: Path, params: DictConfig | None = None, title: str | None = None) -> Path:
    sweep_dir = Path(sweep_dir)
    jobs = collect(sweep_dir)
    if not jobs:
        raise DataError(sweep_dir, "no finished jobs (metrics/evaluation.json) found in this sweep folder")
    summary = summarise(jobs)
    title = title or f"Sweep report: {sweep_dir.name} ({len(jobs)} jobs)"
    png = curve_figure_png(
        {n: g["mean"] for n, g in summary["groups"].items()}, title, {n: g["std"] for n, g in summary["groups"].items()}
    )
    atomic_write_bytes(sweep_dir / "report.png", png)
    atomic_write_text(sweep_dir / "report.md", markdown(summary, title))
    write_json(sweep_dir / "report.json", summary)
    if params is not None and OmegaConf.select(params, "tracking.enabled", default=False):
        _log_report(params, sweep_dir, summary)
    logger.info("report: %s", sweep_dir / "report.md")
    return sweep_dir / "report.md"


def _log_report(params: DictConfig, sweep_dir: Path, summary: dict) -> None:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(str(params.tracking.uri))
    experiment = client.get_experiment_by_name(str(params.tracking.experiment))
    if experiment is None:
        return
    run = client.create_run(
        experiment.experiment_id, run_name=f"report-{sweep_dir.name}", tags={"ippal.step": "report"}
    )
    for name, g in summary["groups"].items():
        key = name.replace(" / ", "_").replace(" ", "")
        for metric, (mean, _) in (("auc_miou", g["auc_miou"]), ("final_miou", g["final_miou"])):
            if math.isfinite(mean):
                client.log_metric(run.info.run_id, f"{key}/{metric}", mean)
    for name in ("report.md", "report.png", "report.json"):
        client.log_artifact(run.info.run_id, str(sweep_dir / name))
    client.set_terminated(run.info.run_id, "FINISHED")


def main() -> None:
    parser = argparse.ArgumentParser(description="Write the comparison report of a finished sweep.")
    parser.add_argument("sweep_dir")
    parser.add_argument("--title", default=None)
    args = parser.parse_args()
    configure_logging()
    try:
        write_report(Path(args.sweep_dir), title=args.title)
    except IppalError as exc:
        logger.error("%s", exc)
        sys.exit(2)


if __name__ == "__main__":
    main()
