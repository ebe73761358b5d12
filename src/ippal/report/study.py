"""Study reports: groups of jobs compared with intervals over seeds, built from job records only.

A *group* is the jobs that differ only in the seed; groups differ in the config factors that vary in
the study. Per group, over its seeds, the report gives the AUC mIoU over one labelled-image range common
to every job, the final mIoU, the images to reach the reference planner's final mIoU, and paired
differences seed by seed against the reference planner and the ``random`` acquisition control
(:mod:`ippal.report.comparison` computes them, :mod:`ippal.report.study_text` writes the Markdown).

Writes ``report.md``, ``report.png`` and ``report.json`` into the study folder, offline.

**Pixel cost** (``--cost pixels``; the sweep report with ``evaluation.cost_axis: pixels``): the same
report with labelled (human) pixels in place of labelled images, written as ``report_pixels.md``,
``.png`` and ``.json``; jobs whose records hold no pixel cost are *not recorded* there.

    python -m ippal.report.study --collect sweeps/study_planners docs/studies/study_planners
    python -m ippal.report.study docs/studies/study_planners        # the report from the records only
    python -m ippal.report.study --all docs/studies                 # every study report, docs/findings.md and
                                                                    # the study tables in docs/*.md (report.embed)
    python -m ippal.report.study docs/studies/study_x --cost pixels  # report_pixels.md: cost in labelled pixels
"""

from __future__ import annotations

import argparse
import logging
import math
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ippal.core.atomic import atomic_write_bytes, atomic_write_text
from ippal.core.errors import DataError, IppalError
from ippal.core.jsonio import write_json
from ippal.core.logs import configure_logging
from ippal.report.comparison import summarise
from ippal.report.curves import curve_figure_png
from ippal.report.embed import refresh_pages
from ippal.report.findings import write_findings
from ippal.report.records import COSTS, JobRecord, collect, load_records
from ippal.report.study_text import REPORT_STEM, markdown

logger = logging.getLogger("ippal.report.study")  # not __name__: run as __main__, it would not be under "ippal"

COST_TITLE = {"images": "", "pixels": ", cost in labelled pixels"}
"""What a report's default title adds for its label cost."""


def write_study_report(
    records: Sequence[JobRecord],
    folder: Path,
    title: str,
    reference: str = "coverage",
    control: str = "random",
    cost: str = "images",
) -> dict[str, Any]:
    """Write ``report.md``, ``report.png`` and ``report.json`` of ``records`` into ``folder`` (for
    ``cost="pixels"``: ``report_pixels.*``, curves against labelled pixels); the summary."""
    if not records:
        raise DataError(folder, "no job records to report on")
    summary = summarise(records, reference, control, cost)
    summary["title"] = title
    groups = {n: g for n, g in summary["groups"].items() if g["mean"]}  # a group without the cost: no curve
    span = tuple(summary["common_range"]) if summary["common_range"] else None
    png = curve_figure_png(
        {n: g["mean"] for n, g in groups.items()},
        f"{title}\nmean over seeds, bands: 95 % t-interval",
        {n: g["ci95_half"] for n, g in groups.items()},
        span,
        x_key=COSTS[cost],
    )
    stem = REPORT_STEM[cost]
    atomic_write_bytes(folder / f"{stem}.png", png)
    atomic_write_text(folder / f"{stem}.md", markdown(summary, title))
    write_json(folder / f"{stem}.json", summary)
    logger.info("report: %s", folder / f"{stem}.md")
    return summary


def build(
    study_dir: Path,
    title: str | None = None,
    reference: str = "coverage",
    control: str = "random",
    cost: str = "images",
) -> dict:
    """The report of ``study_dir`` from its committed job records (``study_dir/jobs/*.json``) only (the
    pixel-cost variant for ``cost="pixels"``)."""
    study_dir = Path(study_dir)
    records = load_records(study_dir)
    title = title or f"Study report: {study_dir.name} ({len(records)} jobs)" + COST_TITLE[cost]
    return write_study_report(records, study_dir, title, reference, control, cost)


def log_report(uri: str, experiment: str, folder: Path, summary: dict[str, Any], create: bool = False) -> None:
    """Log the report's files and each group's scores to MLflow as a ``report`` run of ``experiment``
    (created when ``create``, with its artifacts in ``mlartifacts/`` beside a SQLite database; otherwise
    nothing is logged where it does not exist). A pixel-cost report is a run ``report_pixels-<folder>``
    with ``<group>/auc_miou_pixels`` and ``<group>/d_auc_pixels_vs_reference``."""
    from ippal.tracking.store import ensure_experiment, open_client, sqlite_path

    client = open_client(uri, "tracking.uri")
    found = client.get_experiment_by_name(experiment)
    if found is None and not create:
        return
    if found is None:
        database = sqlite_path(uri)  # artifacts beside a SQLite database, as the sweeps keep them
        artifacts = (Path(database).parent / "mlartifacts").resolve().as_uri() if database else None
        experiment_id = ensure_experiment(client, experiment, artifacts)
    else:
        experiment_id = found.experiment_id
    cost = summary.get("cost", "images")
    stem, suffix = REPORT_STEM[cost], "" if cost == "images" else f"_{cost}"
    run = client.create_run(experiment_id, run_name=f"{stem}-{folder.name}", tags={"ippal.step": "report"})
    for name, g in summary["groups"].items():
        key = re.sub(r"[^0-9A-Za-z_.\-/ ]", "-", name.replace(" / ", "_").replace(" ", ""))
        values = {
            f"auc_miou{suffix}": g["auc_miou"]["mean"],
            "final_miou": g["final_miou"]["mean"],
            f"d_auc{suffix}_vs_reference": (g["vs_reference"] or {}).get("auc_miou", {}).get("mean", math.nan),
        }
        for metric, value in values.items():
            if value is not None and math.isfinite(value):
                client.log_metric(run.info.run_id, f"{key}/{metric}", value)
    for name in (f"{stem}.md", f"{stem}.png", f"{stem}.json"):
        client.log_artifact(run.info.run_id, str(folder / name))
    client.set_terminated(run.info.run_id, "FINISHED")


def study_dirs(root: Path) -> list[Path]:
    """The study folders under ``root``: those holding a ``jobs/`` folder."""
    return sorted(p.parent for p in Path(root).glob("*/jobs") if p.is_dir())


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Study reports from committed job records (docs/studies/<study>).")
    parser.add_argument("study_dir", nargs="?", help="a study folder with jobs/*.json; its report is rebuilt")
    parser.add_argument("--collect", nargs=2, metavar=("SWEEP_DIR", "DEST"), help="copy the finished jobs' records")
    parser.add_argument(
        "--all",
        metavar="ROOT",
        help="rebuild the report of every study folder under ROOT, then the findings page and the generated study "
        "tables of the pages beside ROOT (ippal.report.embed)",
    )
    parser.add_argument(
        "--findings", default=None, help="with --all: the claims page (default findings.md beside ROOT; + .json)"
    )
    parser.add_argument("--title", default=None)
    parser.add_argument("--reference", default="coverage", help="planner of the paired differences (default coverage)")
    parser.add_argument("--control", default="random", help="acquisition control of the same planner (default random)")
    parser.add_argument(
        "--cost",
        choices=list(COSTS),
        default="images",
        help="label cost of the report: images (report.md, default) or pixels (report_pixels.md: AUC and pixels to "
        "reach over labelled pixels; the findings page of --all stays image-based)",
    )
    parser.add_argument("--tracking-uri", default=None, help="also log each report to this MLflow tracking URI")
    parser.add_argument("--experiment", default=None, help="MLflow experiment (default: the study folder's name)")
    args = parser.parse_args(argv)
    configure_logging()
    try:
        if sum(x is not None for x in (args.study_dir, args.collect, args.all)) != 1:
            parser.error("give one of: STUDY_DIR, --collect SWEEP_DIR DEST, --all ROOT")
        if args.collect:
            collect(Path(args.collect[0]), Path(args.collect[1]))
            folders = [Path(args.collect[1])]
        elif args.all:
            folders = study_dirs(Path(args.all))
            if not folders:
                logger.warning("%s: no study folder (one with jobs/*.json): only the findings page", args.all)
        else:
            folders = [Path(args.study_dir)]
        for folder in folders:
            summary = build(folder, args.title if len(folders) == 1 else None, args.reference, args.control, args.cost)
            if args.tracking_uri:
                log_report(args.tracking_uri, args.experiment or folder.name, folder, summary, create=True)
        if args.all:
            write_findings(Path(args.all), Path(args.findings) if args.findings else None)
            refresh_pages(Path(args.all))
    except IppalError as exc:
        logger.error("%s", exc)
        sys.exit(2)


if __name__ == "__main__":
    main()
