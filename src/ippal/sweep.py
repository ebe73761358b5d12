"""Sweeps: run whole experiments as Hydra jobs, one folder per job (``python -m ippal.sweep -m ...``).

Each job runs the same step functions as the DVC stages (:mod:`ippal.pipeline.chain`) in its own
folder, ``<sweep dir>/<overrides>/``, sharing ``tile_dataset`` and ``pretrain`` outputs with every job
of the same dataset and pre-training configuration (:mod:`ippal.pipeline.jobs`). Examples::

    python -m ippal.sweep -m planner=coverage,frontier,cmaes seed=0,1,2
    python -m ippal.sweep -m hydra/launcher=joblib hydra.launcher.n_jobs=2 planner=coverage,frontier seed=0,1
    python -m ippal.sweep -m experiment=paper_potsdam hydra/launcher=submitit_slurm

MLflow: before the jobs fan out, :class:`SweepCallback` creates the study's experiment and database
(under the database's file lock, :mod:`ippal.tracking.store`) or, with ``sweep.tracking: server``,
starts ``mlflow server`` on 127.0.0.1 that every job writes through. Each job ends its parent run
with the job's status. After the sweep it writes the comparison report (:mod:`ippal.report.sweep`).

Resuming: the same command again skips every job whose folder holds its finished results
(:func:`ippal.pipeline.jobs.finished_job`; ``sweep.resume=false`` runs them again), on any launcher.
A job whose config finished in another study under the same sweeps root is copied from there
(:mod:`ippal.pipeline.reuse`; ``sweep.reuse=false`` runs it). A job whose folder is gone but whose
record is committed under ``sweep.records`` (``docs/studies``) is restored from it, results only
(:mod:`ippal.pipeline.restore`; ``sweep.records=null`` runs it).
"""

from __future__ import annotations

import atexit
import logging
import os
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf, open_dict

from ippal.config.resolvers import register_resolvers
from ippal.config.root import find_project_root
from ippal.core.errors import IppalError
from ippal.core.progress import PROGRESS_ENV

logger = logging.getLogger("ippal.sweep")  # not __name__: run as __main__, it would not be under "ippal"
register_resolvers()


def _conf_dir() -> str | None:
    """``$IPPAL_CONF`` or the project's ``conf/``; None where there is no project (see below)."""
    if "IPPAL_CONF" in os.environ:
        return str(Path(os.environ["IPPAL_CONF"]))
    try:
        return str(find_project_root() / "conf")
    except IppalError:
        # A launcher's worker (Ray, submitit) imports this module to unpickle the sweep's callback and
        # task in whatever folder it was started; it gets the composed job config and composes nothing.
        return None


CONF_DIR = _conf_dir()
SERVER_ENV = "IPPAL_SWEEP_TRACKING_URI"
SETUP_ERROR_ENV = "IPPAL_SWEEP_SETUP_ERROR"  # Hydra turns callback exceptions into warnings


def experiment_params(cfg: DictConfig) -> DictConfig:
    """The experiment config of a job (the sweep's own settings and Hydra's removed)."""
    data = OmegaConf.to_container(cfg, resolve=False)
    assert isinstance(data, dict)
    data.pop("hydra", None)  # runtime-only values (output_dir, ...) that cannot be resolved outside a job
    resolved = OmegaConf.to_container(OmegaConf.create(data), resolve=True)
    assert isinstance(resolved, dict)
    resolved.pop("sweep", None)
    params = OmegaConf.create(resolved)
    uri = os.environ.get(SERVER_ENV)
    with open_dict(params):
        if uri:
            params.tracking.uri = uri
        elif not params.tracking.get("uri"):
            # One database for the whole study, at the directory the sweep was started from.
            params.tracking.uri = f"sqlite:///{(_original_cwd() / 'mlflow.db').resolve()}"
    return params


def _quiet_mlflow() -> None:
    """No telemetry; and no "View run ... at: http://..." lines that MLflow prints to stdout for every
    run ended on a server: a job logs its parent run's link once (every step would print two)."""
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
    os.environ.setdefault("MLFLOW_SUPPRESS_PRINTING_URL_TO_STDOUT", "true")


def _sequential_launcher() -> bool:
    """Whether the jobs run one after another in this process (Hydra's basic launcher)."""
    if not HydraConfig.initialized():
        return True
    target = str(OmegaConf.select(HydraConfig.get(), "launcher._target_", default="") or "")
    return target.endswith("BasicLauncher")


def _original_cwd() -> Path:
    return Path(hydra.utils.get_original_cwd()) if HydraConfig.initialized() else Path.cwd()


def _resolve_dir(path: str) -> Path:
    p = Path(path)
    return p if p.is_absolute() else _original_cwd() / p


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="sweep")
def main(cfg: DictConfig) -> float:
    from ippal.core.logs import set_levels
    from ippal.pipeline.jobs import prepare_shared, prune_maps, run_job
    from ippal.pipeline.restore import restore_job
    from ippal.pipeline.reuse import copy_job, log_copy_if_copied

    _quiet_mlflow()
    set_levels()  # Hydra configured the handlers (hydra.job_logging in conf/sweep.yaml)
    if not _sequential_launcher():
        # Parallel jobs share one terminal: their bars would overwrite each other. Log lines only.
        os.environ.setdefault(PROGRESS_ENV, "0")
    job_dir = Path(HydraConfig.get().runtime.output_dir)
    if os.environ.get(SETUP_ERROR_ENV):
        raise IppalError(f"the sweep's MLflow set-up failed, no job runs: {os.environ[SETUP_ERROR_ENV]}")
    params = experiment_params(cfg)
    records = _resolve_dir(cfg.sweep.records) if cfg.sweep.records else None
    try:
        from ippal.schema import validate_experiment

        validate_experiment(params)  # ranges and `+key` typos, as `ippal compose` checks them
        rule = excluded_by(params, cfg.sweep.get("exclude") or [])
        if rule is not None:
            logger.info("job %s is excluded by sweep.exclude[%d]: not run", job_dir.name, rule)
            return float("nan")
        done_before = _results_without_running(cfg, params, job_dir, records)
        if cfg.sweep.shared_only:
            if done_before is not None:
                # A job that will be copied or restored needs no pre-training: on a new machine a study
                # whose jobs all have records would otherwise pre-train every seed again for nothing.
                logger.info(
                    "job %s: %s, so it needs no shared stages; sweep.shared_only: nothing computed",
                    job_dir.name,
                    _DONE_BEFORE[done_before[0]].format(done_before[1]),
                )
                return float("nan")
            shared_root = _resolve_dir(cfg.sweep.shared_dir)
            shared_root.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=shared_root, prefix=".shared-only-") as scratch:
                done = prepare_shared(params, Path(scratch), shared_root)  # links go to the scratch folder
            logger.info("job %s: its shared stages are ready (%s); sweep.shared_only: not run", job_dir.name, done)
            return float("nan")
        if done_before is None:
            _set_aside_other_platform(params, job_dir, cfg.sweep.resume)
            run_job(params, job_dir, _resolve_dir(cfg.sweep.shared_dir), resume=cfg.sweep.resume)
        elif done_before[0] == "finished":
            logger.info(
                "job %s finished before with this config (job.json): not run again (sweep.resume=false runs it)",
                job_dir.name,
            )
            log_copy_if_copied(params, job_dir)
        elif done_before[0] == "copy":
            copy_job(done_before[1], job_dir, params)
        else:
            restore_job(done_before[1], job_dir, params)
    except IppalError as exc:
        logger.error("job %s failed: %s", job_dir.name, exc)
        raise
    except Exception:
        # Hydra's basic launcher runs every job of the sweep before it raises a failed job's error, and
        # says nothing about it until then: name the job, with the traceback (a bug, not bad input), now.
        logger.exception("job %s failed with an unexpected error", job_dir.name)
        raise
    if not cfg.sweep.keep_maps and (freed := prune_maps(job_dir)):
        logger.info(
            "job %s: its missions' terrain maps deleted (%.0f MB; sweep.keep_maps=false)", job_dir.name, freed / 1e6
        )
    summary = (job_dir / "metrics" / "summary.json").read_text()
    import json

    return float(json.loads(summary)["auc"]["miou"])


_DONE_BEFORE = {
    "finished": "it finished before with this config ({})",
    "copy": "it will be copied from the finished job {}",
    "record": "it will be restored from the committed record {}",
}


def _results_without_running(
    cfg: DictConfig, params: DictConfig, job_dir: Path, records: Path | None
) -> tuple[str, Path] | None:
    """Where a job's results come from without running it (with ``sweep.resume``), in this order:
    ``("finished", job_dir)`` its own finished folder, ``("copy", folder)`` a finished job of the same
    config elsewhere under the sweeps root (``sweep.reuse``), ``("record", path)`` a committed record
    with its results digest (``sweep.records``); None when it has to run."""
    from ippal.config.platform import here, key
    from ippal.pipeline.jobs import finished_job
    from ippal.pipeline.restore import find_recorded
    from ippal.pipeline.reuse import find_finished
    from ippal.report.records import platform_of_job

    if not cfg.sweep.resume:
        return None
    from ippal.pipeline.platform_plan import accepted_platform

    platforms = {
        "reuse": [here(), None],  # this machine's results first, then any platform's
        "run": [here()],
        "seed": [accepted_platform(job_dir, int(params.seed))],  # the sweep's plan for the job's seed
    }[cfg.sweep.other_platforms]
    for platform in platforms:
        if finished_job(params, job_dir) and platform in (None, key(platform_of_job(job_dir))):
            return "finished", job_dir
        if cfg.sweep.reuse and (source := find_finished(params, job_dir.parent.parent, job_dir, platform)):
            return "copy", source
        if records is not None and (record := find_recorded(params, records, platform, job_dir.parent.name)):
            return "record", record
    return None


def _set_aside_other_platform(params: DictConfig, job_dir: Path, resume: bool) -> None:
    """Before a job runs in ``job_dir``: if the folder holds this config's finished results of another
    platform (``sweep.other_platforms=run``), say so and empty it, so that nothing of them is resumed."""
    from ippal.config.platform import label
    from ippal.pipeline.jobs import finished_job
    from ippal.pipeline.reuse import clear_job_folder
    from ippal.report.records import platform_of_job

    if resume and finished_job(params, job_dir):
        logger.info(
            "job %s: its finished results were computed on %s, not on the platform its seed takes: run here "
            "(sweep.other_platforms)",
            job_dir.name,
            label(platform_of_job(job_dir)),
        )
        clear_job_folder(job_dir)


_ABSENT = object()


def excluded_by(params: DictConfig, exclude: Any) -> int | None:
    """The index of the first ``sweep.exclude`` entry that the job config ``params`` matches, or None.

    An entry matches when, for every key, the job's value at that config key is the entry's value or
    one of its list of values (compared as plain values; ``1`` and ``1.0`` are equal).

    Raises:
        ConfigError: an entry names a key that the experiment config does not have.
    """
    from ippal.core.errors import ConfigError

    for i, entry in enumerate(exclude):
        matched = True
        for key, wanted in entry.items():
            value = OmegaConf.select(params, str(key), default=_ABSENT)
            if value is _ABSENT:
                raise ConfigError(
                    f"sweep.exclude[{i}].{key}", wanted, "a key of the experiment config, e.g. planner.name"
                )
            options = OmegaConf.to_container(wanted) if OmegaConf.is_list(wanted) else wanted
            options = list(options) if isinstance(options, (list, tuple)) else [options]
            plain = OmegaConf.to_container(value, resolve=True) if OmegaConf.is_config(value) else value
            if plain not in options:
                matched = False
                break
        if matched:
            return i
    return None


class SweepCallback(Callback):
    """Prepares MLflow before jobs fan out and writes the comparison report when all are done."""

    def __init__(self, tracking: str = "sqlite", port: int = 5077, report: bool = True) -> None:
        self.tracking = tracking
        self.port = int(port)
        self.report = bool(report)
        self.server: subprocess.Popen | None = None

    def __getstate__(self) -> dict[str, Any]:
        # Parallel launchers (joblib) pickle the callbacks into every worker; the server process
        # handle (thread locks) stays with the launching process, which alone stops the server.
        state = self.__dict__.copy()
        state["server"] = None
        return state

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        from ippal.core.logs import set_levels

        set_levels()  # MLflow's database set-up below logs at INFO through its own handler
        _quiet_mlflow()
        os.environ.pop(SETUP_ERROR_ENV, None)
        try:
            from ippal.pipeline.platform_plan import write_plan

            write_plan(config)  # before the jobs fan out: which platform's results each seed takes
        except Exception:
            # Without a plan every job takes only this machine's results (the strict choice), and says nothing.
            logger.exception("the sweep's platform plan failed: every job takes only this machine's results")
        try:
            self._prepare_tracking(config)
        except Exception as exc:
            # Hydra only warns about a failing callback and starts the jobs anyway; they check this.
            os.environ[SETUP_ERROR_ENV] = f"{type(exc).__name__}: {exc}"
            raise

    def _prepare_tracking(self, config: DictConfig) -> None:
        params = experiment_params(config)
        from ippal.config.params import typed_section
        from ippal.tracking.config import TrackingConfig

        tracking = typed_section(params, "tracking", TrackingConfig)
        if not tracking.enabled:
            return
        from ippal.tracking.store import ensure_experiment, open_client

        root = _original_cwd()
        backend = tracking.resolved_uri(root)
        if self.tracking == "server":
            if not backend.startswith("sqlite"):
                raise ValueError(
                    "sweep.tracking=server runs a local server on a sqlite database; set tracking.uri "
                    "to null or sqlite:///... (or point tracking.uri at your own server)"
                )
            if _port_in_use(self.port):
                raise RuntimeError(
                    f"sweep.port={self.port}: 127.0.0.1:{self.port} is already in use (another MLflow server, "
                    "perhaps of an interrupted sweep?); stop it or choose another sweep.port"
                )
            open_client(backend, "tracking.uri")  # create and migrate the database (locked) before the server
            artifacts = root / "mlartifacts"
            self.server = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "mlflow",
                    "server",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    str(self.port),
                    "--backend-store-uri",
                    backend,
                    "--artifacts-destination",
                    str(artifacts),
                    "--workers",
                    "1",
                ],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                env={**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true"},
            )
            atexit.register(self._stop_server)  # also when a job fails and on_multirun_end never comes
            uri = f"http://127.0.0.1:{self.port}"
            _wait_for(uri + "/health", 90.0)
            os.environ[SERVER_ENV] = uri
            backend = uri
        # The database is created and migrated once, under its file lock, before any job starts; an
        # http(s) server is probed here, so an unreachable one stops the sweep before any job runs.
        artifact = (root / "mlartifacts").resolve().as_uri() if backend.startswith("sqlite") else None
        ensure_experiment(open_client(backend, "tracking.uri"), tracking.experiment, artifact)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        try:
            if self.report:
                from ippal.report.sweep import write_report

                sweep_dir = Path(config.hydra.sweep.dir)
                if not sweep_dir.is_absolute():
                    sweep_dir = _original_cwd() / sweep_dir
                if any(sweep_dir.glob("*/metrics/evaluation.json")):
                    write_report(sweep_dir, experiment_params(config))
                else:  # every job excluded (sweep.exclude); a failed job skips this (its error ends the sweep)
                    logger.warning("no job of %s has results: no report written", sweep_dir)
        finally:
            self._stop_server()

    def _stop_server(self) -> None:
        if self.server is None:
            return
        server, self.server = self.server, None
        server.terminate()
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()
        os.environ.pop(SERVER_ENV, None)


def _port_in_use(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        return probe.connect_ex(("127.0.0.1", port)) == 0


def _wait_for(url: str, timeout: float) -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        try:
            with urllib.request.urlopen(url, timeout=2) as response:
                if response.status == 200:
                    return
        except OSError:
            time.sleep(0.5)
    raise RuntimeError(f"mlflow server did not answer {url} within {timeout:.0f} s")


if __name__ == "__main__":
    if CONF_DIR is None:
        try:
            find_project_root()
        except IppalError as exc:
            sys.exit(f"error: {exc}")
    main()
