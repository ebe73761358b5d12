"""How far each study of a sweeps folder is: jobs finished, copied, excluded, unfinished, to run, and time left.

A study runs over several sessions; this reads what is on disk and starts nothing::

    python -m ippal.report.progress sweeps

For each study folder (``sweeps/<study>/``, ``shared`` aside) it expands the grid of the study's last sweep
(``multirun.yaml``: ``hydra.sweeper.params`` and the command line's overrides, in the order Hydra's basic
sweeper launches them) and finds each grid point's job folder by its overrides (``.hydra/overrides.yaml``).
A point is *excluded* when ``sweep.exclude`` matches it (judged from the grid's own values: a group's
option name is its ``name``), *finished* when its folder holds ``job.json`` (*copied* when that names
``reused_from``), *unfinished* when its folder exists without (running, or stopped midway), else *to run*.
The time left is the median seconds of the study's jobs run in their own folder, per planner and
acquisition where such jobs finished, else over all of them, times the jobs unfinished or to run, divided
by the jobs the sweep's launcher runs at once (joblib's ``n_jobs``; 1 for the basic launcher).
With ``--copies`` each waiting point's config is composed as the sweep composes it and looked up among the
finished jobs of the sweeps folder (:func:`ippal.pipeline.reuse.find_finished`) and the committed records
(``sweep.records``, :func:`ippal.pipeline.restore.find_recorded`): those the sweep will copy (``sweep.reuse``)
or restore count apart and add no time (about a second per waiting job); without it they count as to run.
"""

from __future__ import annotations

import argparse
import itertools
import json
import logging
import statistics
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from omegaconf import OmegaConf

from ippal.core.errors import DataError, IppalError
from ippal.core.jsonio import read_json
from ippal.report.records import JOB_RECORD

logger = logging.getLogger("ippal.report.progress")  # not __name__: run as __main__ it would not be under "ippal"

GROUP_NAME_KEYS = {"planner", "acquisition", "annotator", "dataset", "model"}
"""Config groups whose option is selected by name: ``planner=cmaes`` sets ``planner.name: cmaes``."""


def grid(multirun: dict[str, Any]) -> list[dict[str, str]]:
    """The grid points of a sweep, in launch order: override key -> value (strings as written).

    Like Hydra's basic sweeper: the sweeper's ``params`` first, then the command line's task overrides; a key
    given twice keeps its first place and its last value; the product varies the last key fastest."""
    hydra = multirun.get("hydra") or {}
    entries: dict[str, list[str]] = {}
    for key, value in ((hydra.get("sweeper") or {}).get("params") or {}).items():
        entries[str(key)] = [v.strip() for v in str(value).split(",")]
    for override in (hydra.get("overrides") or {}).get("task") or []:
        key, _, value = str(override).partition("=")
        entries[key] = [v.strip() for v in value.split(",")]
    keys = list(entries)
    return [dict(zip(keys, values, strict=True)) for values in itertools.product(*entries.values())]


def _point_config(point: dict[str, str]) -> Any:
    cfg = OmegaConf.create({})
    for key, value in point.items():
        OmegaConf.update(cfg, f"{key}.name" if key in GROUP_NAME_KEYS else key, yaml.safe_load(value))
    return cfg


def excluded(point: dict[str, str], exclude: Sequence[dict[str, Any]]) -> bool | None:
    """Whether ``sweep.exclude`` drops the grid point; None when an entry needs a key the grid does not set."""
    from ippal.sweep import excluded_by

    cfg = _point_config(point)
    for entry in exclude:
        if any(OmegaConf.select(cfg, str(k), default=None) is None for k in entry):
            return None
    return excluded_by(cfg, OmegaConf.create(list(exclude))) is not None


def _yaml(path: Path) -> Any:
    """A YAML file's content; a malformed one is a :class:`DataError` naming it."""
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise DataError(path, f"not valid YAML: {exc}") from None


PASS_KEYS = ("sweep.shared_only",)
"""Overrides of a pass over the grid that do not make another job: the shared-stage pass that
``scripts/run_studies.sh`` runs before a parallel sweep writes ``sweep.shared_only=True`` into the
overrides.yaml of every job folder, which keeps it until the sweep itself reaches that job."""


def _folder_key(overrides: Sequence[str]) -> frozenset[str]:
    """The overrides as a set of ``key=value`` with each value in one spelling (its YAML value as JSON): Hydra's
    sweeper parses the grid's ``false,true`` and writes ``False`` / ``True`` into a job's overrides.yaml.
    :data:`PASS_KEYS` are left out."""
    return frozenset(_canonical(str(o)) for o in overrides if str(o).partition("=")[0].lstrip("+") not in PASS_KEYS)


def _canonical(override: str) -> str:
    key, sep, value = override.partition("=")
    if not sep:
        return override
    try:
        return f"{key}={json.dumps(yaml.safe_load(value), sort_keys=True, default=str)}"
    except yaml.YAMLError:
        return override


@dataclass
class StudyProgress:
    name: str
    jobs: int = 0
    excluded: int = 0
    unknown: int = 0
    finished: int = 0
    copied: int = 0
    unfinished: int = 0
    to_run: int = 0
    to_copy: int | None = None
    """Waiting points a finished job elsewhere will be copied for (``--copies``); None: not looked up."""
    seconds: list[float] = field(default_factory=list)
    seconds_left: float | None = 0.0
    at_once: int = 1
    """Jobs the last sweep's launcher runs at the same time."""


def jobs_at_once(multirun: dict[str, Any]) -> int:
    """How many jobs the sweep's launcher runs at the same time: joblib's ``n_jobs`` (negative: all cores but
    ``-n_jobs - 1``, as joblib counts), else 1."""
    import os

    launcher = (multirun.get("hydra") or {}).get("launcher") or {}
    if "joblib" not in str(launcher.get("_target_", "")).lower():
        return 1
    n = launcher.get("n_jobs")
    if not isinstance(n, int) or isinstance(n, bool) or n == 0:
        return 1
    return n if n > 0 else max(1, (os.cpu_count() or 1) + 1 + n)


def _copy_source(point: dict[str, str], study: Path, platform: str | None) -> Path | None:
    """The finished job the sweep would copy for grid ``point`` of ``study`` (see the module docstring), made
    on the platform of key ``platform`` (None: any)."""
    from hydra import compose, initialize_config_dir

    from ippal.pipeline.reuse import find_finished
    from ippal.sweep import CONF_DIR, experiment_params

    if CONF_DIR is None:
        raise IppalError("--copies composes the jobs' configs: run it inside the project (or set IPPAL_CONF)")
    from ippal.pipeline.restore import find_recorded

    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("sweep", overrides=[f"{k}={v}" for k, v in point.items()])
    params = experiment_params(cfg)
    for accepted in dict.fromkeys([platform, None] if cfg.sweep.other_platforms == "reuse" else [platform]):
        found = find_finished(params, study.parent, study / "(not started)", accepted)
        if found is None and cfg.sweep.get("records"):  # relative to where the sweep is started, as it does
            found = find_recorded(params, Path(cfg.sweep.records), accepted, study.name)
        if found is not None:
            return found
    return None


def study_progress(study: Path, copies: bool = False) -> StudyProgress:
    """The state of ``study`` (a folder of job folders and the ``multirun.yaml`` of its last sweep); with
    ``copies``, also which waiting points the sweep will copy (see the module docstring)."""
    multirun_file = study / "multirun.yaml"
    if not multirun_file.is_file():
        raise DataError(multirun_file, "not found: not a sweep folder (run `python -m ippal.sweep -m ...` first)")
    multirun = _yaml(multirun_file)
    if not isinstance(multirun, dict):
        raise DataError(multirun_file, "expected Hydra's multirun config (a mapping with hydra.sweeper.params)")
    exclude = list((multirun.get("sweep") or {}).get("exclude") or [])
    folders: dict[frozenset[str], Path] = {}
    for overrides_file in study.glob("*/.hydra/overrides.yaml"):
        folders[_folder_key(_yaml(overrides_file) or [])] = overrides_file.parent.parent
    out = StudyProgress(study.name, to_copy=0 if copies else None, at_once=jobs_at_once(multirun))
    from ippal.config.platform import here, key
    from ippal.pipeline.platform_plan import accepted_platform
    from ippal.report.records import platform_of_job

    # A job finished on a platform its seed does not take runs again (sweep.other_platforms).
    policy = (multirun.get("sweep") or {}).get("other_platforms", "seed")
    any_platform = policy == "reuse"

    def taken(seed: str) -> str:
        return accepted_platform(study / "(any job)", int(seed)) if policy == "seed" else here()

    by_group: dict[tuple[str, str], list[float]] = {}
    waiting: list[tuple[str, str]] = []
    for point in grid(multirun):
        out.jobs += 1
        folder = folders.get(_folder_key(f"{k}={v}" for k, v in point.items()))
        is_excluded = excluded(point, exclude)
        group = (point.get("planner", ""), point.get("acquisition", ""))
        if is_excluded:
            out.excluded += 1
        elif (
            folder is not None
            and (folder / JOB_RECORD).is_file()
            and (any_platform or key(platform_of_job(folder)) == taken(point.get("seed", "0")))
        ):
            out.finished += 1
            record = read_json(folder / JOB_RECORD)
            if record.get("reused_from"):
                out.copied += 1
            elif record.get("seconds"):
                seconds = float(sum(record["seconds"].values()))
                out.seconds.append(seconds)
                by_group.setdefault(group, []).append(seconds)
        elif (
            copies and out.to_copy is not None and _copy_source(point, study, taken(point.get("seed", "0"))) is not None
        ):
            out.to_copy += 1
        else:
            out.unknown += is_excluded is None
            if folder is not None:
                out.unfinished += 1
            else:
                out.to_run += 1
            waiting.append(group)
    if waiting and not out.seconds:
        out.seconds_left = None
    else:
        overall = statistics.median(out.seconds) if out.seconds else 0.0
        out.seconds_left = (
            sum(statistics.median(by_group[g]) if g in by_group else overall for g in waiting) / out.at_once
        )
    return out


def _hours(seconds: float | None) -> str:
    return "unknown (no job timed yet)" if seconds is None else f"{seconds / 3600:.1f}"


def table(rows: Sequence[StudyProgress]) -> str:
    """The Markdown table :func:`main` prints."""
    with_copies = any(r.to_copy is not None for r in rows)
    lines = [
        "| study | grid | excluded | finished (copied) | unfinished | to run |"
        + (" to copy |" if with_copies else "")
        + " median job (min) | jobs at once | hours left |",
        "|---|---|---|---|---|---|" + ("---|" if with_copies else "") + "---|---|---|",
    ]
    for r in rows:
        median = f"{statistics.median(r.seconds) / 60:.1f}" if r.seconds else "—"
        unknown = f" ({r.unknown} maybe excluded)" if r.unknown else ""
        copy = f" {r.to_copy} |" if with_copies else ""
        lines.append(
            f"| {r.name} | {r.jobs} | {r.excluded} | {r.finished} ({r.copied}) | {r.unfinished} | "
            f"{r.to_run}{unknown} |{copy} {median} | {r.at_once} | {_hours(r.seconds_left)} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    from ippal.core.logs import configure_logging

    configure_logging()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sweeps", type=Path, nargs="?", default=Path("sweeps"), help="the sweeps folder")
    parser.add_argument("--copies", action="store_true", help="find the waiting jobs the sweep will copy")
    args = parser.parse_args(argv)
    try:
        studies = sorted(p for p in args.sweeps.iterdir() if p.is_dir() and (p / "multirun.yaml").is_file())
        if not studies:
            raise DataError(args.sweeps, "holds no study folder (sweeps/<study>/multirun.yaml)")
        logger.info("%s", table([study_progress(s, args.copies) for s in studies]))
    except (IppalError, OSError) as exc:
        logger.error("error: %s", exc)
        sys.exit(2)


if __name__ == "__main__":
    main()
