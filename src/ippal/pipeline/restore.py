"""Restoring a finished job's results from its committed record when its sweep folder is gone.

A study's durable output is its committed records (``docs/studies/<study>/jobs/*.json``,
:mod:`ippal.report.records`); the sweep folders that hold the jobs' models and data stay on the machine
that ran them and can be lost (a new machine, a wiped disk). So that a finished job is still never run
again, a sweep job that is finished neither in its own folder nor elsewhere under the sweeps root
(:mod:`ippal.pipeline.reuse`) looks under ``sweep.records`` for a committed record with the same
**results digest** (:func:`ippal.config.results.results_digest`, a hash of everything its results depend
on). If it finds one, it writes a *results-only* job folder from it: ``params.yaml`` (the job's config),
``metrics/evaluation.json`` and ``metrics/summary.json`` (the record's rows and summary) and, last,
``job.json`` naming the record (``restored_from``) and, for a record of another study, the job it was
copied from (``reused_from``), with the two result plots drawn from the rows as ``evaluate`` draws them.
The folder has no models, labelled sets or mission pictures; it is a finished job
for :func:`ippal.pipeline.jobs.finished_job`, for collecting (which writes the same record back) and for
copies into further studies.

Records collected before digests were recorded get theirs from :func:`stamp_records`, which composes each
record's job from the study's preset and the record's factors with the current code and checks that the
composed job has the record's identity (``python -m ippal.pipeline.restore STUDY_DIR OVERRIDES...``).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from ippal.config.results import results_digest
from ippal.core.errors import DataError, IppalError
from ippal.core.jsonio import read_json, write_json
from ippal.report.records import DIGEST_KEY, JOB_RECORD, PLATFORM_KEY, load_record

logger = logging.getLogger("ippal.pipeline.restore")  # its name under `python -m` too (else __main__: unset level)


def find_recorded(
    params: DictConfig, records_root: Path, platform: str | None = None, study: str | None = None
) -> Path | None:
    """The first committed record ``records_root/<study>/jobs/*.json`` whose results digest is that of
    ``params`` and, where ``platform`` is given, whose platform has that :func:`ippal.config.platform.key`;
    None when there is none (or ``records_root`` does not exist).

    The records of ``study`` (the job's own study, its sweep folder's name) come first, then the others
    sorted by path: a study's job is restored from its own record, not from another study's copy of it
    (which would name it a copy of itself, ``reused_from``)."""
    from ippal.config.platform import key

    digest = results_digest(params)
    paths = sorted(Path(records_root).glob("*/jobs/*.json"))
    for path in sorted(paths, key=lambda path: path.parent.parent.name != study):  # stable: own study first
        try:
            data = read_json(path)
        except DataError:
            logger.warning("%s: not a readable record, passed over", path)
            continue
        if not isinstance(data, dict) or data.get(DIGEST_KEY) != digest:
            continue
        if platform is None or key(data.get(PLATFORM_KEY)) == platform:
            return path
    return None


def restore_job(record_path: Path, job_root: Path, params: DictConfig) -> None:
    """Make ``job_root`` a results-only finished job from the record in ``record_path`` (module docstring).

    Whatever an earlier, unfinished attempt left in ``job_root`` (but Hydra's files) is removed first;
    ``job.json`` is written last, so an interrupted restore is restored again.

    Raises:
        DataError: the record is malformed (no evaluation rows, ...): checked before anything is removed.
    """
    from ippal.pipeline.layout import Layout
    from ippal.pipeline.reuse import clear_job_folder, log_copy

    load_record(record_path)  # a malformed record stops here, naming the file, with job_root untouched
    data = read_json(record_path)
    clear_job_folder(job_root)
    config = data.get("config") or {}
    layout = Layout(job_root)
    layout.metrics.mkdir(parents=True, exist_ok=True)
    (job_root / "params.yaml").write_text(OmegaConf.to_yaml(params, sort_keys=False))
    write_json(
        layout.metrics / "evaluation.json",
        {"inference": config.get("evaluation.inference"), "iterations": data["iterations"]},
    )
    write_json(layout.metrics / "summary.json", data.get("summary") or {})
    _plot(params, data["iterations"], layout)
    seconds = data.get("seconds") or {}
    record: dict[str, Any] = {
        "seconds": {} if seconds.get("job") is None else {"job": seconds["job"]},
        "shared_seconds": dict(seconds.get("shared") or {}),
        "restored_from": str(record_path),
        DIGEST_KEY: data[DIGEST_KEY],
    }
    if data.get("threads") is not None:
        record["threads"] = data["threads"]
    if data.get(PLATFORM_KEY) is not None:
        record[PLATFORM_KEY] = data[PLATFORM_KEY]  # the record's machine made these numbers, not this one
    study = record_path.parent.parent.name
    reused_from = data.get("reused_from")
    if reused_from is None and study != job_root.parent.name:
        reused_from = f"{study}/{data.get('job', record_path.stem)}"
    if reused_from is not None:
        record["reused_from"] = reused_from
    log_copy(params, job_root, reused_from or f"{study}/{data.get('job', record_path.stem)}")
    write_json(job_root / JOB_RECORD, record)
    logger.info(
        "job %s: its results are in the committed record %s (its folder is gone): restored, not run again",
        job_root.name,
        record_path,
    )


def _plot(params: DictConfig, rows: list[dict], layout: Any) -> None:
    """``plots/active_learning.png`` and ``plots/per_class_iou.png`` of the record's rows, as ``evaluate`` draws
    them (against labelled images where the rows hold no pixel cost)."""
    from ippal.config.params import typed_section
    from ippal.core.atomic import atomic_write_bytes
    from ippal.pipeline.evaluate import COST_X, _title
    from ippal.pipeline.evaluation_config import EvaluationConfig
    from ippal.report.curves import curve_figure_png, per_class_figure_png

    axis = typed_section(params, "evaluation", EvaluationConfig, required=False).cost_axis
    if axis == "pixels" and any(r.get("labelled_pixels") is None for r in rows):
        axis = "images"
    x_key, title = COST_X[axis], _title(params)
    layout.plots.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(
        layout.plots / "active_learning.png", curve_figure_png({title: rows}, f"active learning: {title}", x_key=x_key)
    )
    classes = list(rows[0]["per_class_iou"])
    atomic_write_bytes(
        layout.plots / "per_class_iou.png", per_class_figure_png(rows, classes, f"test IoU: {title}", x_key=x_key)
    )


# ---------------------------------------------------------------- digests of records collected before them

GROUPS = {"planner": "planner", "acquisition": "acquisition", "dataset": "dataset", "annotator": "annotator"}
"""Record factors that are config groups (``planner=cmaes``); the others are plain keys (``seed=1``)."""


def record_overrides(config: dict[str, Any]) -> list[str]:
    """The sweep overrides that select a record's job within its study's preset (its identifying factors
    but the evaluator, which the preset fixes)."""
    from ippal.report.records import IDENTITY

    keys = {key: config_key for key, config_key, _ in IDENTITY}
    out = []
    for key, value in config.items():
        if key == "evaluation.inference" or key not in keys:
            continue
        if key in GROUPS:
            out.append(f"{GROUPS[key]}={value}")
        elif key == "pretrain.seed" and value == config.get("seed"):
            continue  # the presets tie it to the seed
        else:
            out.append(f"{keys[key]}={json.dumps(value) if isinstance(value, bool) else value}")
    return out


def compose_job(overrides: list[str]) -> DictConfig:
    """The experiment config a sweep job with ``overrides`` runs (``conf/sweep.yaml`` composed as the sweep
    composes it, its ``hydra`` and ``sweep`` sections removed)."""
    from hydra import compose, initialize_config_dir

    from ippal.sweep import CONF_DIR, experiment_params

    if CONF_DIR is None:
        raise IppalError("composing a sweep job needs the project's conf/ (run inside the project or set IPPAL_CONF)")
    with initialize_config_dir(CONF_DIR, version_base="1.3"):
        cfg = compose("sweep", overrides=overrides)
    return experiment_params(cfg)


def stamp_records(study_dir: Path, overrides: list[str]) -> list[Path]:
    """Give every record of ``study_dir/jobs/`` that lacks a results digest the digest of its job composed
    from ``overrides`` (the study's sweep command: ``experiment=<preset>``, ``dataset=...``) and the
    record's factors; the files changed.

    Raises:
        DataError: a composed job's identity differs from its record's (the overrides are not its study's).
    """
    from ippal.report.records import IDENTITY

    changed = []
    for path in sorted(Path(study_dir).glob("jobs/*.json")):
        data = read_json(path)
        if data.get(DIGEST_KEY):
            continue
        config = data["config"]
        params = compose_job([*overrides, *record_overrides(config)])
        for key, config_key, fallback in IDENTITY:
            composed = OmegaConf.select(params, config_key, default=fallback)
            composed = OmegaConf.to_container(composed) if OmegaConf.is_config(composed) else composed
            if composed != config.get(key, fallback):
                found = config.get(key)
                problem = f"config[{key!r}] is {found!r} but the job composed from {overrides} has {composed!r}"
                raise DataError(path, problem)
        inference = OmegaConf.select(params, "evaluation.inference.method", default=None) or OmegaConf.select(
            params, "inference.method", default=None
        )  # evaluation.inference null: the test set is predicted with the experiment's inference
        if config.get("evaluation.inference") not in (None, inference):
            raise DataError(
                path, f"evaluation.inference is {config['evaluation.inference']!r}, the composed job's {inference!r}"
            )
        data[DIGEST_KEY] = results_digest(params)
        write_json(path, data)
        changed.append(path)
    logger.info("%s: %d records given their results digest", study_dir, len(changed))
    return changed


def main(argv: list[str] | None = None) -> int:
    from ippal.core.logs import configure_logging

    parser = argparse.ArgumentParser(
        prog="python -m ippal.pipeline.restore",
        description="Give the records of a study that lack one the results digest of their job, composed from "
        "the study's sweep overrides and each record's factors with this code.",
    )
    parser.add_argument("study_dir", type=Path, help="docs/studies/<study>")
    parser.add_argument("overrides", nargs="+", help="the study's sweep overrides, e.g. experiment=study_planners_core")
    args = parser.parse_args(argv)
    configure_logging()
    try:
        stamp_records(args.study_dir, args.overrides)
    except IppalError as exc:
        logger.error("%s", exc)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
