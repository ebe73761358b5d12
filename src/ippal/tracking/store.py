"""Opening the MLflow tracking store safely: the first use of a SQLite database, a half-made database,
an unreachable server.

* **SQLite first use.** MLflow creates and migrates a new database in the first process that opens
  it. Two processes doing so at once race on the schema migrations ("table _alembic_tmp_tags already
  exists"), and the loser can leave the file half-migrated so that every later process fails. Every
  client on a SQLite URI is therefore created under a file lock next to the database
  (``mlflow.db.lock``), so only one process at a time creates or migrates it.
* **Half-made database** (leftover ``_alembic_tmp_*`` tables of a failed migration): one that holds no
  runs yet is the remains of a failed first use and is created afresh; leftover copies next to a
  complete schema are dropped; anything else stops with a message naming the file and what to do.
* **Unreachable server.** MLflow retries HTTP requests for minutes before it gives up with a long
  traceback. An ``http(s)://`` URI is probed on ``/health`` with a short timeout first, and a server
  that does not answer is reported at once, naming the config key and its value.
"""

from __future__ import annotations

import contextlib
import logging
import sqlite3
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any

from ippal.core.errors import ConfigError, DataError, IppalError

log = logging.getLogger(__name__)

PROBE_TIMEOUT_S = 5.0
"""Seconds a tracking server has to answer ``/health`` before the stage stops."""
LOCK_TIMEOUT_S = 600.0
"""Seconds to wait for another process that creates or migrates the same SQLite database."""
TMP_PREFIX = "_alembic_tmp_"

EXPERIMENT_KIND_TAG = "mlflow.experimentKind"
EXPERIMENT_KIND = "custom_model_development"
"""Marks an experiment as model training (runs and metrics), not GenAI development (traces)."""


def sqlite_path(uri: str) -> Path | None:
    """The database file of a ``sqlite:///`` URI; None for other URIs and in-memory databases."""
    if not uri.startswith("sqlite:"):
        return None
    from sqlalchemy.engine import make_url

    database = make_url(uri).database
    if not database or database == ":memory:":
        return None
    return Path(database)


def lock_path(database: Path) -> Path:
    return database.with_name(database.name + ".lock")


def open_client(uri: str, key: str = "tracking.uri") -> Any:
    """An ``MlflowClient`` for ``uri``; ``key`` names the setting the URI came from in error messages.

    Raises:
        ConfigError: an ``http(s)`` tracking server that does not answer within
            :data:`PROBE_TIMEOUT_S`.
        DataError: a SQLite database left half-migrated that cannot be repaired without losing runs.
        IppalError: MLflow cannot open the store (the message says why).
    """
    database = sqlite_path(uri)
    if database is None:
        if uri.startswith(("http://", "https://")):
            probe_server(uri, key)
        return _client(uri, key)
    from filelock import FileLock, Timeout

    database.parent.mkdir(parents=True, exist_ok=True)
    try:
        with FileLock(str(lock_path(database)), timeout=LOCK_TIMEOUT_S):
            repair_half_made(database)
            return _client(uri, key)
    except Timeout as exc:
        raise DataError(
            lock_path(database),
            f"another process has held this lock for {LOCK_TIMEOUT_S:.0f} s while creating or migrating "
            f"{database.name}; if no such process is left, delete the lock file and run again",
        ) from exc


def _client(uri: str, key: str) -> Any:
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient
    from sqlalchemy.exc import SQLAlchemyError

    try:
        return MlflowClient(tracking_uri=uri)
    except (MlflowException, SQLAlchemyError, OSError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise IppalError(f"{key} = {uri!r}: MLflow cannot open this tracking store: {first}") from exc


def probe_server(uri: str, key: str = "tracking.uri", timeout: float = PROBE_TIMEOUT_S) -> None:
    """Raise :class:`ConfigError` unless the MLflow server at ``uri`` answers ``/health`` with 200."""
    url = uri.rstrip("/") + "/health"
    try:
        with urllib.request.urlopen(url, timeout=timeout) as response:
            status = response.status
    except urllib.error.HTTPError as exc:
        status = exc.code
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "reason", None) or exc
        raise ConfigError(
            key, uri, f"an MLflow tracking server that answers {url} within {timeout:g} s (got: {reason})"
        ) from None
    if status != 200:
        raise ConfigError(key, uri, f"an MLflow tracking server; {url} answered HTTP {status}")


def repair_half_made(database: Path) -> None:
    """Repair a SQLite tracking database that a failed migration left behind, or explain it.

    Call it holding the database's lock. A missing, empty or complete database is left alone.
    """
    if not database.exists() or database.stat().st_size == 0:
        return
    state = _inspect(database)
    leftovers = state["leftovers"]
    if not leftovers:
        return  # complete, or an older MLflow's database that MLflow itself upgrades or explains
    if state["runs"] == 0:
        log.warning(
            "%s: MLflow database left half-made by a failed first use (leftover tables %s) and holding "
            "no runs: creating it afresh",
            database,
            ", ".join(leftovers),
        )
        for suffix in ("", "-journal", "-wal", "-shm"):
            database.with_name(database.name + suffix).unlink(missing_ok=True)
        return
    from mlflow.store.db.utils import _get_latest_schema_revision

    head = _get_latest_schema_revision()
    orphans = [t for t in leftovers if t[len(TMP_PREFIX) :] in state["tables"]]
    if state["version"] == head and orphans == leftovers:
        # Every migration completed (in the process that won the race); the leftovers are copies
        # abandoned by the loser next to their complete tables. A later upgrade would trip over them.
        with contextlib.closing(sqlite3.connect(database, timeout=60)) as con, con:
            for table in leftovers:
                con.execute(f'DROP TABLE "{table}"')
        log.warning("%s: dropped leftover tables of an abandoned MLflow migration: %s", database, ", ".join(leftovers))
        return
    raise DataError(
        database,
        f"MLflow database left half-migrated (schema version {state['version']}, this MLflow expects {head}; "
        f"leftover tables {', '.join(leftovers)}), probably by two processes that created it at the same "
        f"time. It holds {state['runs']} runs: keep a copy, then drop the leftover tables "
        f"(sqlite3 {database} 'DROP TABLE <name>') and run `mlflow db upgrade sqlite:///{database}`; "
        "or delete the file if you do not need its runs",
    )


def _inspect(database: Path) -> dict[str, Any]:
    try:
        with contextlib.closing(sqlite3.connect(f"file:{database}?mode=ro", uri=True, timeout=60)) as con:
            tables = {row[0] for row in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            version = None
            if "alembic_version" in tables:
                row = con.execute("SELECT version_num FROM alembic_version").fetchone()
                version = row[0] if row else None
            runs = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] if "runs" in tables else 0
    except sqlite3.DatabaseError as exc:
        raise DataError(
            database, f"not a readable SQLite database ({exc}); move it away or point tracking.uri elsewhere"
        ) from exc
    leftovers = sorted(t for t in tables if t.startswith(TMP_PREFIX))
    return {"tables": tables, "version": version, "runs": int(runs), "leftovers": leftovers}


def ensure_experiment(client: Any, name: str, artifact_location: str | None) -> str:
    """The id of experiment ``name``, created if absent, tagged as model training.

    MLflow 3 UIs that open experiments by kind read the ``mlflow.experimentKind`` tag; experiments
    created before ippal set it get it too.
    """
    exp = client.get_experiment_by_name(name)
    if exp is None:
        try:
            return client.create_experiment(
                name, artifact_location=artifact_location, tags={EXPERIMENT_KIND_TAG: EXPERIMENT_KIND}
            )
        except Exception:  # created concurrently by another process (over HTTP: no lock)
            exp = client.get_experiment_by_name(name)
            if exp is None:
                raise
    if exp.tags.get(EXPERIMENT_KIND_TAG) != EXPERIMENT_KIND:
        client.set_experiment_tag(exp.experiment_id, EXPERIMENT_KIND_TAG, EXPERIMENT_KIND)
    return exp.experiment_id


def ui_link(uri: str, experiment_id: str, run_id: str | None = None) -> str:
    """The MLflow UI address of an experiment (or run) in the model-training view.

    MLflow 3.18's UI chooses between its GenAI and model-training views by the ``workflowType``
    query parameter, else by the browser's last choice, else GenAI; the link asks for training.
    For a SQLite URI the address assumes ``mlflow ui --host 127.0.0.1 --port 5000``.
    """
    base = uri.rstrip("/") if uri.startswith(("http://", "https://")) else "http://127.0.0.1:5000"
    page = f"#/experiments/{experiment_id}" + (f"/runs/{run_id}" if run_id else "")
    return f"{base}/{page}?workflowType=machine_learning"
