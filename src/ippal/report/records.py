"""Job records: a finished sweep job's results and identifying config as one small JSON file.

A study's report is built from its committed records (``docs/studies/<study>/jobs/<job>.json``) alone,
never from the sweep folders, which stay on the machine that ran them. A record holds:

* ``config``: the factors that identify the job (:data:`IDENTITY`: planner, acquisition, dataset, seed,
  start corner, informed prior, sensor rate, initialisation, annotator, pseudo labels, evaluation's
  predictor);
* ``iterations``: the rows of ``metrics/evaluation.json`` (labelled images, test mIoU, accuracy, F1,
  ECE, per-class scores and whatever else evaluation writes, e.g. ``signal_*`` keys, and the label cost
  ``labelled_pixels`` (human pixels), ``clicks``, ``pseudo_pixels``, ``pseudo_accuracy``: absent or null in
  records of jobs run before label costs were recorded, whose pixel cost is then *not recorded*);
* ``summary``: ``metrics/summary.json``;
* ``seconds``: the job's own steps (``job.json``; ``job`` is their sum) and the shared stages it
  linked (``tile_dataset`` / ``pretrain`` computed once per configuration in ``sweeps/shared/``,
  keyed by their folder so that a study counts each once);
* ``reused_from`` (only where set): the ``<study>/<job>`` folder a job was copied from because it had the
  same config (:mod:`ippal.pipeline.reuse`); its seconds are those of that run;
* ``results_digest`` (records collected before 2026-12-16 were given theirs by
  ``python -m ippal.pipeline.restore``): :func:`ippal.config.results.results_digest` of the job's config, by
  which a sweep whose job folder is gone finds its finished results here (:mod:`ippal.pipeline.restore`);
* ``threads`` (only where ``job.json`` recorded it): the job's torch intra-op threads. CPU results are
  bit-identical only at the same count, so a job reproduces at its recorded ``OMP_NUM_THREADS``;
* ``platform``: the machine that computed the job (:func:`ippal.config.platform.fingerprint`; a copy's or a
  restored job's is its source's). Reports pair only jobs of one platform; records collected before
  platforms were recorded hold :data:`ippal.config.platform.LEGACY` (``python -m ippal.pipeline.platforms``).

    python -m ippal.report.study --collect sweeps/study_planners docs/studies/study_planners
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from ippal.config.results import results_digest
from ippal.core.errors import DataError
from ippal.core.jsonio import read_json, write_json

logger = logging.getLogger(__name__)

JOB_RECORD = "job.json"
"""Written into a job folder last, after its results and its MLflow parent run's FINISHED status."""

PLATFORM_KEY = "platform"
"""The platform the job was computed on (:mod:`ippal.config.platform`) in ``job.json`` and in its record."""

DIGEST_KEY = "results_digest"
"""The job's results digest (:func:`ippal.config.results.results_digest`) in ``job.json`` and in its record."""

IDENTITY: tuple[tuple[str, str, Any], ...] = (
    ("planner", "planner.name", None),
    ("acquisition", "acquisition.name", None),
    ("dataset", "dataset.name", None),
    ("seed", "seed", 0),
    ("mission.start", "mission.start", "top_left"),
    ("mapping.informed_prior", "mapping.informed_prior", True),
    ("mapping.sensor_rate_hz", "mapping.sensor_rate_hz", 0.0),
    ("pretrain.enabled", "pretrain.enabled", True),
    ("pretrain.seed", "pretrain.seed", 0),
    ("annotator", "annotator.name", "dense"),
    ("labelling.pseudo_labels", "labelling.pseudo_labels.enabled", False),
)
"""(record key, config key, value for an older job whose config lacks the key). ``evaluation.inference``
(the method the test set was predicted with, from ``metrics/evaluation.json``) is added to these."""

NAMED_ONLY_WHEN_SET = ("annotator", "labelling.pseudo_labels")
"""Identity keys added after records were first committed: left out of a record's file-name hash while
they hold their fallback, so that re-collecting an old job keeps its file name (and replaces its record)."""

FACTORS = (*(key for key, _, _ in IDENTITY if key != "seed"), "evaluation.inference")
"""The config factors a study's groups differ in (everything identifying but the seed)."""

COSTS = {"images": "labelled_images", "pixels": "labelled_pixels"}
"""A label cost a report counts (``--cost``) -> the evaluation row key that holds it (``labelled_pixels``:
pixels a person or the oracle labelled, pseudo labels excluded)."""


def job_complete(job_root: Path) -> bool:
    """Whether ``job_root`` holds a finished job's files: :data:`JOB_RECORD`, ``metrics/summary.json`` and
    ``params.yaml`` (cheap: sweeps call it on every folder; ``ippal.pipeline.jobs.finished_job`` also
    compares the config, and :func:`record_is_of` the record's digest)."""
    return all(
        p.is_file() for p in (job_root / JOB_RECORD, job_root / "metrics" / "summary.json", job_root / "params.yaml")
    )


def record_is_of(job_root: Path, digest: str) -> bool:
    """Whether the :data:`JOB_RECORD` of ``job_root`` belongs to the config of results digest ``digest``
    (a record without one, from before digests, is taken to): a folder where a job of another config was
    stopped midway, before 2026-12-24, holds the earlier job's record and metrics beside the stopped job's
    ``params.yaml``, and is not that job finished."""
    recorded = read_json(job_root / JOB_RECORD).get(DIGEST_KEY)
    return recorded is None or recorded == digest


@dataclass(frozen=True)
class JobRecord:
    """One job of a study. ``rows`` are its evaluation rows, in iteration order."""

    name: str
    config: dict[str, Any]
    rows: list[dict[str, Any]]
    summary: dict[str, Any] = field(default_factory=dict)
    seconds: float | None = None
    """The job's own steps in seconds (shared stages excluded); None where unknown."""
    shared_seconds: dict[str, float] = field(default_factory=dict)
    """Shared stage folder name -> its seconds."""
    reused_from: str | None = None
    """``<study>/<job>`` the job was copied from (:mod:`ippal.pipeline.reuse`; its seconds are that run's);
    None for a job run in its own folder."""
    threads: int | None = None
    """The torch threads the job ran with (``job.json``); None where not recorded (jobs finished before
    2026-12-15, all run by the basic launcher on the 2-core machine)."""
    results_digest: str | None = None
    """:func:`ippal.config.results.results_digest` of the job's config (:data:`DIGEST_KEY`): a sweep whose
    job has this digest takes the record for its finished results (:mod:`ippal.pipeline.restore`); None in
    records collected before digests were recorded and not stamped since."""
    platform: dict[str, Any] | None = None
    """The machine the job was computed on (:func:`ippal.config.platform.fingerprint`); None where not
    recorded (a job folder made before platforms were recorded and not stamped since)."""

    @property
    def platform_key(self) -> str | None:
        """:func:`ippal.config.platform.key` of :attr:`platform`: two jobs pair only when theirs are equal."""
        from ippal.config.platform import key

        return key(self.platform)

    @property
    def seed(self) -> int:
        return int(self.config["seed"])

    def factors(self) -> tuple[Any, ...]:
        """The values of :data:`FACTORS` (hashable: lists as tuples)."""
        return tuple(_hashable(self.factor(k)) for k in FACTORS)

    def factor(self, key: str) -> Any:
        """One of :data:`FACTORS` as :meth:`factors` gives it."""
        return self.config.get(key)

    def curve(self, key: str, cost: str = "images") -> tuple[list[float], list[float]]:
        """The label cost (:data:`COSTS`: labelled images, or human pixels) and ``key`` per iteration (NaN
        where a row lacks it or holds null; see :meth:`cost_recorded`)."""
        if cost == "images":
            x = [float(r["labelled_images"]) for r in self.rows]
        else:
            x = [as_number(r.get(COSTS[cost])) for r in self.rows]
        return x, [as_number(r.get(key)) for r in self.rows]

    def cost_recorded(self, cost: str) -> bool:
        """Whether every row holds the label cost ``cost`` (labelled images always; pixels only in records of
        jobs run since label costs are recorded)."""
        return all(math.isfinite(x) for x in self.curve("miou", cost)[0])

    def to_dict(self) -> dict[str, Any]:
        out = {
            "job": self.name,
            "config": self.config,
            "iterations": self.rows,
            "summary": self.summary,
            "seconds": {"job": self.seconds, "shared": self.shared_seconds},
        }
        if self.reused_from is not None:
            out["reused_from"] = self.reused_from
        if self.threads is not None:
            out["threads"] = self.threads
        if self.results_digest is not None:
            out[DIGEST_KEY] = self.results_digest
        if self.platform is not None:
            out[PLATFORM_KEY] = self.platform
        return out


def _hashable(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


def as_number(value: Any) -> float:
    """``value`` as a float; NaN for null or anything but a number."""
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan


def record_of(job_root: Path) -> JobRecord:
    """The record of the finished job in ``job_root`` (see :func:`job_complete`).

    Raises:
        DataError: a file is missing or unreadable (named).
    """
    evaluation = read_json(job_root / "metrics" / "evaluation.json")
    params = OmegaConf.load(job_root / "params.yaml")
    config: dict[str, Any] = {}
    for key, config_key, fallback in IDENTITY:
        value = OmegaConf.select(params, config_key, default=fallback)
        if value is None and fallback is None:
            raise DataError(job_root / "params.yaml", f"no {config_key!r}: not an ippal job config")
        config[key] = OmegaConf.to_container(value) if OmegaConf.is_config(value) else value
    config["evaluation.inference"] = evaluation.get("inference") or OmegaConf.select(
        params, "evaluation.inference.method", default=None
    )
    record = read_json(job_root / JOB_RECORD) if (job_root / JOB_RECORD).is_file() else {}
    steps = record.get("seconds") or {}
    seconds = round(sum(float(v) for v in steps.values()), 1) if steps else None
    summary_path = job_root / "metrics" / "summary.json"
    summary = read_json(summary_path) if summary_path.is_file() else {}
    return JobRecord(
        job_root.name,
        config,
        list(evaluation["iterations"]),
        summary,
        seconds,
        _shared(job_root) or {str(k): float(v) for k, v in (record.get("shared_seconds") or {}).items()},
        record.get("reused_from"),
        _threads(record.get("threads"), job_root / JOB_RECORD),
        results_digest(params),
        platform_of_job(job_root),
    )


def platform_of_job(job_root: Path) -> dict[str, Any] | None:
    """The platform a finished (or copied, or restored) job in ``job_root`` was computed on: its
    ``job.json``'s, else, for a job restored before platforms were recorded, that of the record it was
    restored from; None where neither says.

    Raises:
        DataError: ``job.json`` or the record it names holds a platform that is not a JSON object.
    """
    path = job_root / JOB_RECORD
    record = read_json(path) if path.is_file() else {}
    if record.get(PLATFORM_KEY) is not None:
        return _platform(record[PLATFORM_KEY], path)
    source = record.get("restored_from")
    if source and Path(source).is_file():
        return _platform(read_json(Path(source)).get(PLATFORM_KEY), Path(source))
    return None


def _platform(value: Any, path: Path) -> dict[str, Any] | None:
    """A recorded platform (None where absent); anything but a JSON object with a ``cpu_model`` is a DataError."""
    if value is None:
        return None
    if not isinstance(value, Mapping) or "cpu_model" not in value:
        raise DataError(path, f"'{PLATFORM_KEY}' must be an object with cpu_model, isa, torch, ..., got {value!r}")
    return dict(value)


def _threads(value: Any, path: Path) -> int | None:
    """A recorded thread count (None where absent); anything but a whole number >= 1 is a DataError."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise DataError(path, f"'threads' must be a whole number >= 1 (torch's intra-op threads), got {value!r}")
    return value


def _shared(job_root: Path) -> dict[str, float]:
    """Seconds of the shared stages whose outputs are linked into ``job_root`` (their ``complete.json``)."""
    out = {}
    for link in (job_root / "data" / "world", job_root / "data" / "models" / "model_00"):
        if not link.is_symlink():
            continue
        for folder in link.resolve().parents:
            marker = folder / "complete.json"
            if marker.is_file():
                out[folder.name] = float(read_json(marker).get("seconds", math.nan))
                break
    return out


def record_file_name(record: JobRecord) -> str:
    """``<planner>-<acquisition>-<dataset>-s<seed>-<hash>.json``: the same job gives the same name, whatever
    sweep folder (and job number) it ran in, so collecting two sweeps of one study merges them."""
    c = record.config
    fallbacks = {key: fallback for key, _, fallback in IDENTITY}
    hashed = {k: v for k, v in c.items() if not (k in NAMED_ONLY_WHEN_SET and v == fallbacks[k])}
    digest = hashlib.sha256(json.dumps(hashed, sort_keys=True, default=str).encode()).hexdigest()[:8]
    return f"{c['planner']}-{c['acquisition']}-{c['dataset']}-s{c['seed']}-{digest}.json"


def _provenance_rank(job_root: Path) -> int:
    """0 for a job that ran in ``job_root``, 1 for one restored from a record, 2 for a copy (``reused_from``)."""
    data = read_json(job_root / JOB_RECORD)
    return 2 if data.get("reused_from") else 1 if data.get("restored_from") else 0


def finished_jobs(sweep_dir: Path) -> list[tuple[Path, JobRecord]]:
    """The finished jobs under ``sweep_dir``, one ``(folder, record)`` per job, sorted by record file name.

    A finished job has its job record, ``metrics/evaluation.json`` and results of its own ``params.yaml``.
    One job held twice (a copy beside the folder it was copied from, as a renumbered grid leaves them) is
    taken once: first a folder of the platform that the jobs which ran in this sweep at its seed have (a
    comparison pairs only jobs of one platform, so a seed's restored record of another machine, beside the
    same job copied from this machine's study, must not win); then the folder in which it ran, then a
    restored one, then a copy; of two alike, the last by path (as one folder per job would give).
    Unfinished folders are logged and left out.
    """
    sweep_dir = Path(sweep_dir)
    folders = sorted({p.parent for p in sweep_dir.glob("**/params.yaml") if (p.parent / "metrics").is_dir()})
    finished = [f for f in folders if job_complete(f) and (f / "metrics" / "evaluation.json").is_file()]
    finished = [f for f in finished if record_is_of(f, results_digest(OmegaConf.load(f / "params.yaml")))]
    for folder in sorted(set(folders) - set(finished)):
        logger.warning("%s: not finished (no %s or metrics): left out", folder, JOB_RECORD)
    records = {folder: record_of(folder) for folder in finished}
    ran_on: dict[int, set[str | None]] = {}
    for folder, record in records.items():
        if _provenance_rank(folder) == 0:
            ran_on.setdefault(record.seed, set()).add(record.platform_key)

    def order(folder: Path) -> tuple[bool, int, Path]:
        record = records[folder]
        of_the_seeds_platform = record.seed not in ran_on or record.platform_key in ran_on[record.seed]
        return of_the_seeds_platform, -_provenance_rank(folder), folder

    chosen: dict[str, tuple[Path, JobRecord]] = {}
    for folder in sorted(finished, key=order):
        record = records[folder]
        name = record_file_name(record)
        if name in chosen:
            logger.info("%s holds the same job as %s: %s is taken", folder.name, chosen[name][0].name, folder.name)
        chosen[name] = (folder, record)
    return [chosen[name] for name in sorted(chosen)]


def collect(sweep_dir: Path, dest: Path) -> list[Path]:
    """Copy the record of every finished job under ``sweep_dir`` (:func:`finished_jobs`) into ``dest/jobs/``;
    the files written.

    Raises:
        DataError: ``sweep_dir`` holds no finished job.
    """
    jobs_dir = Path(dest) / "jobs"
    jobs = finished_jobs(sweep_dir)
    if not jobs:
        raise DataError(sweep_dir, f"no finished job ({JOB_RECORD} beside metrics/summary.json) in this sweep folder")
    written = []
    for folder, record in jobs:
        path = jobs_dir / record_file_name(record)
        data = record.to_dict()
        if path.exists():
            committed = read_json(path)
            if isinstance(committed, Mapping) and committed == {**data, "job": committed.get("job")}:
                # The same results under another sweep folder name (a restore numbers the grid anew): keep the
                # committed file, so that collecting again changes nothing in git.
                written.append(path)
                continue
            logger.info("%s replaces %s (the same job)", folder.name, path.name)
        write_json(path, data)
        written.append(path)
    logger.info("collected %d finished jobs of %s into %s", len(written), sweep_dir, jobs_dir)
    return written


def load_record(path: Path) -> JobRecord:
    """A committed record file; a malformed one raises :class:`DataError` naming the file and the key."""
    data = read_json(path)
    if not isinstance(data, Mapping):
        raise DataError(path, "expected a JSON object with config, iterations, summary and seconds")
    config, rows = data.get("config"), data.get("iterations")
    if not isinstance(config, Mapping) or not all(k in config for k in ("planner", "acquisition", "seed")):
        raise DataError(path, "'config' must hold at least planner, acquisition and seed")
    if not isinstance(rows, list) or not rows:
        raise DataError(path, "'iterations' must be a non-empty list of evaluation rows")
    for i, row in enumerate(rows):
        if not isinstance(row, Mapping) or not isinstance(row.get("labelled_images"), (int, float)):
            raise DataError(path, f"iterations[{i}] has no number 'labelled_images'")
        pixels = row.get("labelled_pixels")
        if pixels is not None and (isinstance(pixels, bool) or not isinstance(pixels, (int, float)) or pixels < 0):
            raise DataError(path, f"iterations[{i}] 'labelled_pixels' must be a number >= 0 or null, got {pixels!r}")
    seconds = data.get("seconds") or {}
    return JobRecord(
        str(data.get("job", path.stem)),
        {**{k: fallback for k, _, fallback in IDENTITY}, "evaluation.inference": None, **config},
        [dict(r) for r in rows],
        dict(data.get("summary") or {}),
        seconds.get("job"),
        {str(k): float(v) for k, v in (seconds.get("shared") or {}).items() if v is not None},
        data.get("reused_from"),
        _threads(data.get("threads"), path),
        data.get(DIGEST_KEY),
        _platform(data.get(PLATFORM_KEY), path),
    )


def load_records(study_dir: Path) -> list[JobRecord]:
    """Every record in ``study_dir/jobs/`` (sorted by file name).

    Raises:
        DataError: the folder holds no record, or a record is malformed.
    """
    files = sorted((Path(study_dir) / "jobs").glob("*.json"))
    if not files:
        raise DataError(Path(study_dir) / "jobs", "no job records (collect them with --collect SWEEP_DIR DEST)")
    records = [load_record(p) for p in files]
    return tie_pretrain_seed(records)


def tie_pretrain_seed(records: list[JobRecord]) -> list[JobRecord]:
    """``records`` with ``pretrain.seed`` replaced by ``"seed"`` if it equals the seed in every record (the
    study presets tie them: each seed its own pre-trained network), so that it is no factor of its own."""
    if len({r.seed for r in records}) < 2 or any(r.config.get("pretrain.seed") != r.seed for r in records):
        return records
    return [replace(r, config={**r.config, "pretrain.seed": "seed"}) for r in records]
