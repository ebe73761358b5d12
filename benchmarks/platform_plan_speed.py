"""How long a sweep's platform plan spends finding each grid job's finished results in a sweeps folder.

A sweep's callback (:mod:`ippal.pipeline.platform_plan`) composes every job of the grid and matches it
against every finished job folder under the sweeps root (``sweep.reuse``). This times that matching on
a real sweeps folder, for the first ``--jobs`` points of a preset's grid: one search per config
(:func:`ippal.pipeline.reuse.matching_finished`, which reads every folder again for each config, as the
plan did before 2026-12-24) against one :class:`ippal.pipeline.reuse.FinishedJobs` index asked for every
config (it reads each folder once), and checks that both find the same platforms. Composing the configs (Hydra) is
timed apart: both ways pay it. Reads only; writes nothing.

Usage: python benchmarks/platform_plan_speed.py SWEEPS_ROOT [--experiment study_labelling] [--jobs 24]
Results are recorded in docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from ippal.config.platform import key
from ippal.core.logs import configure_logging
from ippal.pipeline.reuse import FinishedJobs, matching_finished
from ippal.report.progress import grid
from ippal.report.records import JOB_RECORD, platform_of_job
from ippal.sweep import experiment_params

logger = logging.getLogger("benchmarks.platform_plan_speed")
CONF = Path(__file__).resolve().parents[1] / "conf"


def grid_configs(experiment: str, jobs: int) -> tuple[list, float]:
    """The first ``jobs`` configs of the preset's sweep grid (Hydra's order) and the seconds composing took."""
    with initialize_config_dir(str(CONF), version_base=None):
        sweep = compose("sweep", overrides=[f"experiment={experiment}"], return_hydra_config=True)
        hydra = OmegaConf.to_container(sweep.hydra, resolve=False)
        hydra["overrides"] = {"task": [f"experiment={experiment}"]}
        points = grid({"hydra": hydra})[:jobs]
        started = time.perf_counter()
        configs = [
            experiment_params(compose("sweep", overrides=[f"{k}={v}" for k, v in point.items()])) for point in points
        ]
    return configs, time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweeps_root", type=Path)
    parser.add_argument("--experiment", default="study_labelling")
    parser.add_argument("--jobs", type=int, default=24)
    args = parser.parse_args()
    configure_logging()
    logger.setLevel(logging.INFO)  # this script's table (configure_logging sets only ippal's loggers)
    folders = sorted(p.parent for p in args.sweeps_root.glob(f"*/*/{JOB_RECORD}"))
    configs, compose_s = grid_configs(args.experiment, args.jobs)

    def platforms(found) -> set[str]:
        return {str(key(platform_of_job(folder))) for folder in found}

    started = time.perf_counter()
    per_config = [platforms(matching_finished(c, folders)) for c in configs]
    per_config_s = time.perf_counter() - started
    started = time.perf_counter()
    index = FinishedJobs(folders)  # reads the folders as the searches need them
    indexed = [platforms(index.matching(c)) for c in configs]
    indexed_s = time.perf_counter() - started
    if indexed != per_config:
        raise SystemExit("the index found other platforms than the search per config: a bug")
    n = len(configs)
    rows = [
        "| finished folders | configs | compose per config (s) | search per config (s) | one index, per config (s) "
        "| matching, all configs: before → after (s) |",
        "|---|---|---|---|---|---|",
        f"| {len(folders)} | {n} | {compose_s / n:.3f} | {per_config_s / n:.3f} | {indexed_s / n:.4f} "
        f"| {per_config_s:.1f} → {indexed_s:.1f} |",
    ]
    logger.info("matching %d grid configs of %s against %s:\n%s", n, args.experiment, args.sweeps_root, "\n".join(rows))


if __name__ == "__main__":
    main()
