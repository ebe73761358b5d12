"""Comparison report of a finished sweep: the study report (:mod:`ippal.report.study`) of its job folders.

Reads the finished job folders (``job.json``, ``params.yaml`` and ``metrics/`` of each, as
:func:`ippal.report.records.record_of` reads them), writes ``report.md``, ``report.png`` and
``report.json`` into the sweep folder (all render offline) and logs them to MLflow as a ``report``
run of the study's experiment. To keep a study's results, collect its records into ``docs/studies/``
(``python -m ippal.report.study --collect``).

With ``--cost pixels``, or a sweep whose experiment sets ``evaluation.cost_axis: pixels``, it also writes
the pixel-cost variant ``report_pixels.md``, ``.png`` and ``.json`` (AUC and pixels to reach over labelled
pixels; :mod:`ippal.report.study`).

    python -m ippal.report.sweep sweeps/study
    python -m ippal.report.sweep sweeps/study --cost pixels
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from ippal.core.errors import DataError, IppalError
from ippal.core.logs import configure_logging
from ippal.report.records import COSTS, finished_jobs
from ippal.report.study import COST_TITLE, log_report, write_study_report

logger = logging.getLogger("ippal.report.sweep")  # not __name__: run as __main__, it would not be under "ippal"


def write_report(
    sweep_dir: Path, params: DictConfig | None = None, title: str | None = None, cost: str | None = None
) -> Path:
    """Write the sweep's report (``report.md``, ...; and ``report_pixels.*`` where ``cost`` is ``pixels``,
    or ``cost`` is None and ``params`` set ``evaluation.cost_axis: pixels``); the path of ``report.md``."""
    sweep_dir = Path(sweep_dir)
    if cost is None:
        cost = str(OmegaConf.select(params, "evaluation.cost_axis", default="images")) if params else "images"
    if cost not in COSTS:
        raise DataError(sweep_dir, f"report cost {cost!r}: expected one of {list(COSTS)}")
    records = [record for _, record in finished_jobs(sweep_dir)]
    if not records:
        raise DataError(sweep_dir, "no finished jobs (job.json beside metrics/) found in this sweep folder")
    for variant in dict.fromkeys(("images", cost)):
        text = title or f"Sweep report: {sweep_dir.name} ({len(records)} jobs)"
        summary = write_study_report(records, sweep_dir, text + COST_TITLE[variant], cost=variant)
        if params is not None and OmegaConf.select(params, "tracking.enabled", default=False):
            log_report(str(params.tracking.uri), str(params.tracking.experiment), sweep_dir, summary)
    return sweep_dir / "report.md"


def main() -> None:
    parser = argparse.ArgumentParser(description="Write the comparison report of a finished sweep.")
    parser.add_argument("sweep_dir")
    parser.add_argument("--title", default=None)
    parser.add_argument(
        "--cost",
        choices=list(COSTS),
        default="images",
        help="also write the report with this label cost: pixels adds report_pixels.md (default: images only)",
    )
    args = parser.parse_args()
    configure_logging()
    try:
        write_report(Path(args.sweep_dir), title=args.title, cost=args.cost)
    except IppalError as exc:
        logger.error("%s", exc)
        sys.exit(2)


if __name__ == "__main__":
    main()
