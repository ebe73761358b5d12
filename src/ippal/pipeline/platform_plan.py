"""Which platform's results each seed of a sweep takes (``sweep.other_platforms=seed``, the default).

Reports pair two jobs of one seed only when one platform made both (:mod:`ippal.config.platform`), so a
seed whose jobs come from two platforms loses its pairs. Before a sweep's jobs fan out, its callback
composes every job of the grid (as the sweep will), finds on which platforms each has finished results
(its own folder, a finished job of the same config under the sweeps root for ``sweep.reuse``, a committed
record under ``sweep.records``) and decides per seed:

* every job of the seed (excluded ones aside) has results made on one platform: the seed takes those,
  nothing of it runs, whatever machine this is. Where several platforms qualify: the one the study's own
  results of the seed are on (its job folders, its records), so that rebuilding a finished study never
  swaps its numbers for a copy's; else this machine's; else the first key;
* otherwise the seed runs here: only results made on this machine are taken, and every other job of the
  seed runs again, so that the whole seed is one platform's.

The plan goes to ``<sweep dir>/platform_plan.json`` (replaced at every sweep's start; a job that finds none
takes only this machine's results) and each seed's decision to the log.
"""

from __future__ import annotations

import logging
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from ippal.config.platform import here, key, label
from ippal.config.results import results_digest
from ippal.core.errors import DataError
from ippal.core.jsonio import read_json, write_json
from ippal.pipeline.reuse import FinishedJobs
from ippal.report.records import DIGEST_KEY, JOB_RECORD, PLATFORM_KEY, platform_of_job

logger = logging.getLogger(__name__)

PLAN = "platform_plan.json"
"""In the sweep's folder: ``{"here": key, "seeds": {"<seed>": key}, "labels": {key: label}}``."""


def record_platforms(records_root: Path | None) -> dict[str, dict[str, set[str]]]:
    """Results digest -> study -> the platform keys of the committed records under ``records_root`` that
    hold it."""
    out: dict[str, dict[str, set[str]]] = defaultdict(lambda: defaultdict(set))
    if records_root is None:
        return out
    for path in sorted(Path(records_root).glob("*/jobs/*.json")):
        try:
            data = read_json(path)
        except DataError:  # a malformed record is named where a job reads it (restore)
            continue
        if isinstance(data, dict) and data.get(DIGEST_KEY):
            out[data[DIGEST_KEY]][path.parent.parent.name].add(str(key(data.get(PLATFORM_KEY))))
    return out


def finished_platforms(params: DictConfig, folders: FinishedJobs) -> set[str]:
    """The platform keys of the finished job folders among ``folders`` whose results config is that of
    ``params`` (``str(None)`` for one that names no platform)."""
    return {str(key(platform_of_job(folder))) for folder in folders.matching(params)}


def decide(
    available: dict[int, list[set[str]]], mine: str, own: dict[int, list[set[str]]] | None = None
) -> dict[int, str]:
    """Per seed, the platform whose results it takes (see the module docstring): ``available[seed]`` holds,
    per job of the seed, the keys of the platforms that have its results, ``own[seed]`` those of the
    study's own results (its folders and records)."""
    out = {}
    for seed, jobs in sorted(available.items()):
        common = set.intersection(*jobs) - {"None"} if jobs else set()
        mine_too = (own or {}).get(seed) or []
        own_common = common & set.intersection(*mine_too) if len(mine_too) == len(jobs) and mine_too else set()
        if own_common:
            out[seed] = sorted(own_common)[0]
        else:
            out[seed] = mine if mine in common or not common else sorted(common)[0]
    return out


def write_plan(config: DictConfig) -> dict[str, Any] | None:
    """Compose the sweep's jobs, decide per seed and write :data:`PLAN` into the sweep's folder; the plan,
    or None where the policy is not ``seed`` or ``sweep.resume`` is off (an old plan is removed first)."""
    from hydra import compose

    from ippal.report.progress import _folder_key, grid
    from ippal.sweep import _resolve_dir, excluded_by, experiment_params

    sweep_dir = Path(str(config.hydra.sweep.dir))
    (sweep_dir / PLAN).unlink(missing_ok=True)
    if not config.sweep.resume or config.sweep.other_platforms != "seed":
        return None
    started = time.perf_counter()
    data = OmegaConf.to_container(config.hydra, resolve=False)
    points = grid({"hydra": data})
    sweeps_root = sweep_dir.parent
    records = record_platforms(_resolve_dir(config.sweep.records) if config.sweep.records else None)
    own: dict[frozenset[str], Path] = {}
    for overrides in sweep_dir.glob("*/.hydra/overrides.yaml"):
        own[_folder_key(OmegaConf.to_container(OmegaConf.load(overrides)))] = overrides.parent.parent
    everywhere = FinishedJobs(sorted(p.parent for p in sweeps_root.glob(f"*/*/{JOB_RECORD}")))
    available: dict[int, list[set[str]]] = defaultdict(list)
    own_results: dict[int, list[set[str]]] = defaultdict(list)
    for point in points:
        overrides = [f"{k}={v}" for k, v in point.items()]
        params = experiment_params(compose("sweep", overrides=overrides))
        if excluded_by(params, config.sweep.get("exclude") or []) is not None:
            continue
        mine_folder = FinishedJobs([f for f in [own.get(_folder_key(overrides))] if f])
        by_study = records.get(results_digest(params), {})
        made_on = finished_platforms(params, everywhere if config.sweep.reuse else mine_folder)
        made_on |= set().union(*by_study.values()) if by_study else set()
        available[int(params.seed)].append(made_on)
        own_results[int(params.seed)].append(
            finished_platforms(params, mine_folder) | by_study.get(sweep_dir.name, set())
        )
    mine = here()
    seeds = decide(available, mine, own_results)
    labels: dict[str, str] = {}
    for seed, chosen in seeds.items():
        jobs = available[seed]
        if chosen == mine and not all(mine in j for j in jobs):
            missing = sum(mine not in j for j in jobs)
            logger.info(
                "seed %d: runs here (%d of its %d jobs have no results made on this machine, and no platform "
                "has results of all of them): only this machine's results are taken",
                seed,
                missing,
                len(jobs),
            )
        else:
            logger.info("seed %d: every job has results made on %s: taken from there", seed, _label_of(chosen))
        labels[chosen] = _label_of(chosen)
    plan = {"here": mine, "seeds": {str(s): k for s, k in seeds.items()}, "labels": labels}
    write_json(sweep_dir / PLAN, plan)
    jobs = sum(map(len, available.values()))
    logger.info("platform plan of %d jobs in %.0f s: %s", jobs, time.perf_counter() - started, sweep_dir / PLAN)
    return plan


def _label_of(platform_key: str) -> str:
    from ippal.config.platform import LEGACY, fingerprint

    for known in (fingerprint(), LEGACY):
        if key(known) == platform_key:
            return label(known)
    return f"the platform {platform_key}"


def accepted_platform(job_dir: Path, seed: int) -> str:
    """The platform key whose results the job of ``seed`` in ``job_dir`` takes: its seed's in the sweep's
    :data:`PLAN`, else (no plan, or no entry) this machine's."""
    path = job_dir.parent / PLAN
    if path.is_file():
        chosen = (read_json(path).get("seeds") or {}).get(str(seed))
        if chosen:
            return str(chosen)
    return here()
