"""Reusing a finished sweep job of the same config from another study instead of running it again.

Studies overlap: the acquisition grid's BALD / random / uniform cells with CMA-ES, MCTS and coverage are
the planner study's jobs, config for config. A job whose results config
(:func:`ippal.pipeline.jobs.finished_job`: every section but ``tracking``) equals that of a finished job
anywhere under the same sweeps root is copied from it (hard links where the file system allows, the
shared-stage symbolic links as they are), with its own ``params.yaml`` and a ``job.json`` that names the
source. ``job.json`` is written last, so a copy that
is interrupted leaves an unfinished job that the next run copies (or runs) again.

In MLflow the copied job gets a parent run of its own in the reusing study's experiment, with the
config's parameters and the copied results (test curves, final values, AUC, pictures) under a ``copied``
child run and the tag ``ippal.reused_from``; the per-step runs (missions, training curves) stay in the
source study's experiment.
"""

from __future__ import annotations

import logging
import os
import shutil
from collections.abc import Iterable, Iterator
from pathlib import Path

import yaml
from omegaconf import DictConfig, OmegaConf

from ippal.core.jsonio import read_json, write_json
from ippal.report.records import DIGEST_KEY, JOB_RECORD, PLATFORM_KEY, platform_of_job, record_is_of

logger = logging.getLogger(__name__)

REUSED_TAG = "ippal.reused_from"
"""MLflow tag of a copied job's parent run: the ``<study>/<job>`` folder it was copied from."""

KEPT = (".hydra", "sweep.log")
"""Files of the reusing job's folder that Hydra wrote for this sweep: kept, never copied over."""


IDENTITY = (("seed",), ("planner", "name"), ("acquisition", "name"), ("dataset", "name"))
"""Config keys two jobs with equal results configs share: a candidate whose ``params.yaml`` differs in one
is passed over after a fast YAML read (libyaml, ~2 ms), without the full comparison (OmegaConf, ~26 ms)."""


def _identity(config: object) -> tuple:
    out = []
    for path in IDENTITY:
        value = config
        for key in path:
            value = value.get(key) if isinstance(value, dict) else None
        out.append(value)
    return tuple(out)


def _quick_identity(params_file: Path) -> tuple | None:
    """:func:`_identity` of a job's ``params.yaml`` (written resolved) by a plain YAML read; None where it
    cannot be read so (the full comparison then decides, and names the problem)."""
    try:
        return _identity(yaml.load(params_file.read_text(encoding="utf-8"), Loader=_LOADER))
    except (OSError, yaml.YAMLError):
        return None


_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class FinishedJobs:
    """The finished job folders among ``folders``, each read at most once (:func:`job_complete`, its
    :data:`IDENTITY` by a fast YAML read, and its full results config when a config of that identity is
    first compared with it), so that finding the matches of many configs (a sweep's platform plan: every
    job of the grid against every finished folder) does not read every folder once per config. Folders
    are read in order and only as far as a search goes (the first match ends :func:`find_finished`'s)."""

    def __init__(self, folders: Iterable[Path]) -> None:
        self._unread = iter(folders)
        self._finished: list[tuple[tuple | None, Path]] = []  # (identity, folder) of those read, in order
        self._configs: dict[Path, dict] = {}  # a candidate's results config, loaded when first compared

    def _read_next(self) -> bool:
        """Read folders up to the next finished one and add it; False when every folder is read."""
        from ippal.pipeline.jobs import job_complete

        for folder in self._unread:
            if job_complete(folder):
                self._finished.append((_quick_identity(folder / "params.yaml"), folder))
                return True
        return False

    def _same(self, folder: Path, target: dict, digest: str) -> bool:
        from ippal.config.results import results_config

        if folder not in self._configs:
            self._configs[folder] = results_config(OmegaConf.load(folder / "params.yaml"))
        return self._configs[folder] == target and record_is_of(folder, digest)

    def matching(self, params: DictConfig) -> Iterator[Path]:
        """The folders, in the order given, whose results config equals that of ``params`` (and whose job
        record holds its digest)."""
        from ippal.config.results import results_config, results_digest

        target = results_config(params)
        digest = results_digest(params)
        identity = _identity(target)
        position = 0
        while position < len(self._finished) or self._read_next():
            quick, folder = self._finished[position]
            position += 1
            # A folder whose params.yaml a plain YAML read could not parse (None) is compared in full.
            if quick in (identity, None) and self._same(folder, target, digest):
                yield folder


def matching_finished(params: DictConfig, folders: Iterable[Path]) -> Iterator[Path]:
    """The finished job folders among ``folders``, in order, whose results config equals that of ``params``."""
    return FinishedJobs(folders).matching(params)


def find_finished(params: DictConfig, sweeps_root: Path, job_root: Path, platform: str | None = None) -> Path | None:
    """The first finished job folder ``sweeps_root/<study>/<job>/`` (sorted by path), other than
    ``job_root``, whose results config equals ``params`` and, where ``platform`` is given, that was computed
    on the platform of that :func:`ippal.config.platform.key`; None when there is none."""
    from ippal.config.platform import key

    here = job_root.resolve()
    folders = [r.parent for r in sorted(sweeps_root.glob(f"*/*/{JOB_RECORD}")) if r.parent.resolve() != here]
    for folder in matching_finished(params, folders):
        if platform is None or key(platform_of_job(folder)) == platform:
            return folder
    return None


def _link_or_copy(source: str, target: str) -> None:
    try:
        os.link(source, target)
    except OSError:  # another file system, or links not allowed: a copy
        shutil.copy2(source, target)


def clear_job_folder(job_root: Path) -> None:
    """Create ``job_root``, or empty it of everything but :data:`KEPT` (what an unfinished attempt left)."""
    job_root.mkdir(parents=True, exist_ok=True)
    for entry in job_root.iterdir():
        if entry.name in KEPT:
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


def copy_job(source: Path, job_root: Path, params: DictConfig) -> None:
    """Make ``job_root`` a finished copy of the job in ``source`` (see the module docstring).

    Whatever an earlier, unfinished attempt left in ``job_root`` (but :data:`KEPT`) is removed first.
    """
    clear_job_folder(job_root)
    for entry in sorted(source.iterdir()):
        if entry.name in (*KEPT, JOB_RECORD, "params.yaml"):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.copytree(entry, job_root / entry.name, symlinks=True, copy_function=_link_or_copy)
        elif entry.is_symlink():
            os.symlink(os.readlink(entry), job_root / entry.name)
        else:
            _link_or_copy(str(entry), str(job_root / entry.name))
    (job_root / "params.yaml").write_text(OmegaConf.to_yaml(params, sort_keys=False))
    from ippal.config.results import results_digest

    record = read_json(source / JOB_RECORD)
    record["reused_from"] = f"{source.parent.name}/{source.name}"
    if (platform := platform_of_job(source)) is not None:
        record[PLATFORM_KEY] = platform  # the source's machine made these numbers
    record[DIGEST_KEY] = results_digest(params)
    log_copy(params, job_root, record["reused_from"])
    write_json(job_root / JOB_RECORD, record)
    logger.info("job %s: the same config finished in %s: copied, not run again", job_root.name, source)


def log_copy(params: DictConfig, job_root: Path, reused_from: str) -> None:
    """Give the copied job a parent run in this study's MLflow experiment (no-op with tracking off): the
    config's parameters, a ``copied`` child run, and the results of ``job_root/metrics`` as ``evaluate``
    logs them (test curves, final values, AUC, pictures), tagged ``ippal.reused_from``; FINISHED. Once: a
    parent run that has the tag is left as it is (:func:`log_copy_if_copied` calls it for finished jobs)."""
    from ippal.config.params import section, typed_section
    from ippal.pipeline.evaluate import log_results
    from ippal.pipeline.evaluation_config import EvaluationConfig
    from ippal.pipeline.layout import Layout
    from ippal.tracking.runs import tracker_for

    tracker = tracker_for(params, job_root)
    if tracker is None or tracker.client.get_run(tracker.parent_id).data.tags.get(REUSED_TAG):
        return  # tracking off, or logged before
    layout = Layout(job_root)
    rows = read_json(layout.metrics / "evaluation.json")["iterations"]
    summary = read_json(layout.metrics / "summary.json")
    by_pixels = typed_section(params, "evaluation", EvaluationConfig, required=False).cost_axis == "pixels"
    with tracker.step("copied", {"reused_from": reused_from}) as handle:
        log_results(tracker, handle, rows, summary, layout, int(section(params, "num_missions")), by_pixels)
    tracker.client.set_tag(tracker.parent_id, REUSED_TAG, reused_from)
    tracker.end_parent("FINISHED")


def log_copy_if_copied(params: DictConfig, job_root: Path) -> None:
    """For a finished job folder: if it is a copy (``job.json`` names ``reused_from``), make sure its MLflow
    parent run exists (copies made before copies were logged get it when their sweep is resumed)."""
    reused_from = read_json(job_root / JOB_RECORD).get("reused_from")
    if reused_from:
        log_copy(params, job_root, str(reused_from))
