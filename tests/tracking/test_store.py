"""Opening the tracking store: first use of SQLite by parallel processes, half-made databases,
unreachable servers, the experiment kind; the parent run's status."""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from ippal.core.errors import ConfigError, DataError, IppalError
from ippal.tracking.config import TrackingConfig
from ippal.tracking.runs import STEP_TAG, Tracker, tracked_step
from ippal.tracking.store import EXPERIMENT_KIND, EXPERIMENT_KIND_TAG, open_client, probe_server

PARAMS = OmegaConf.create({"seed": 0, "planner": {"name": "coverage"}, "tracking": {"experiment": "t"}})


def tracker(db: Path, experiment: str = "t") -> Tracker:
    return Tracker(TrackingConfig(uri=f"sqlite:///{db}", experiment=experiment), PARAMS, db.parent)


def _create_tracker(db: str, barrier, results) -> None:
    os.environ["MLFLOW_DISABLE_TELEMETRY"] = "true"
    import mlflow.tracking  # noqa: F401  (imported before the barrier: the processes start together)

    barrier.wait()
    try:
        t = tracker(Path(db))
        with t.step("pretrain") as run:
            run.log_metrics({"x": 1.0})
        results.put("ok")
    except BaseException as exc:
        results.put(f"{type(exc).__name__}: {str(exc)[:200]}")


def _schema(db: Path) -> tuple[str, list[str]]:
    with contextlib.closing(sqlite3.connect(db)) as con:
        version = con.execute("SELECT version_num FROM alembic_version").fetchone()[0]
        leftovers = [
            r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE name LIKE '\\_alembic%' ESCAPE '\\'")
        ]
    return version, leftovers


def test_processes_creating_a_fresh_database_at_once_all_succeed(tmp_path):
    """Without the lock, two first uses race on MLflow's migrations and corrupt the file for good."""
    from mlflow.store.db.utils import _get_latest_schema_revision

    ctx = multiprocessing.get_context("spawn")
    for trial in range(2):  # the old code failed in every trial
        db = tmp_path / f"race{trial}" / "mlflow.db"
        db.parent.mkdir()
        barrier, results = ctx.Barrier(2), ctx.Queue()
        procs = [ctx.Process(target=_create_tracker, args=(str(db), barrier, results)) for _ in range(2)]
        for p in procs:
            p.start()
        for p in procs:
            p.join(timeout=300)
        outcomes = [results.get(timeout=5) for _ in procs]
        assert outcomes == ["ok"] * 2, f"trial {trial}: {outcomes}"
        assert _schema(db) == (_get_latest_schema_revision(), [])
        client = open_client(f"sqlite:///{db}")
        runs = client.search_runs([client.get_experiment_by_name("t").experiment_id])
        assert sum(r.data.tags[STEP_TAG] == "experiment" for r in runs) >= 1
        assert sum(r.data.tags[STEP_TAG] == "pretrain" for r in runs) == 2


def _older_revision() -> str:
    from alembic.script import ScriptDirectory
    from mlflow.store.db.utils import _get_alembic_config, _get_latest_schema_revision

    script = ScriptDirectory.from_config(_get_alembic_config(""))
    return script.get_revision(_get_latest_schema_revision()).down_revision


def _half_migrate(db: Path) -> None:
    """What the loser of the first-use race leaves: an older schema version and a temporary table."""
    with contextlib.closing(sqlite3.connect(db)) as con, con:
        con.execute("UPDATE alembic_version SET version_num = ?", (_older_revision(),))
        con.execute("CREATE TABLE _alembic_tmp_experiments AS SELECT * FROM experiments")


def test_a_half_made_database_without_runs_is_created_afresh(tmp_path):
    import sqlalchemy
    from mlflow.store.db.utils import _get_latest_schema_revision, _initialize_tables

    db = tmp_path / "mlflow.db"
    engine = sqlalchemy.create_engine(f"sqlite:///{db}")  # as another process would (MLflow caches its stores)
    _initialize_tables(engine)
    engine.dispose()
    _half_migrate(db)
    t = tracker(db)  # the old code failed here, and in every later stage, until the file was deleted
    with t.step("pretrain"):
        pass
    assert _schema(db) == (_get_latest_schema_revision(), [])


def test_a_half_made_database_with_runs_is_explained(tmp_path):
    db = tmp_path / "mlflow.db"
    with tracker(db).step("pretrain"):
        pass
    _half_migrate(db)
    with pytest.raises(DataError) as caught:
        tracker(db)
    message = str(caught.value)
    assert str(db) in message and "half-migrated" in message and "_alembic_tmp_experiments" in message
    assert "mlflow db upgrade" in message and "\n" not in message


def test_leftover_copies_next_to_a_complete_schema_are_dropped(tmp_path):
    """The winner of the race completed every migration; the loser's copies would break the next upgrade."""
    db = tmp_path / "mlflow.db"
    with tracker(db).step("pretrain"):
        pass
    with contextlib.closing(sqlite3.connect(db)) as con, con:
        con.execute("CREATE TABLE _alembic_tmp_runs AS SELECT * FROM runs")
    t = tracker(db)
    assert _schema(db)[1] == []
    assert len(t.client.search_runs([t.experiment_id])) == 2, "the runs are kept"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_server_fails_at_once_naming_the_key(tmp_path):
    uri = f"http://127.0.0.1:{_free_port()}"
    started = time.monotonic()
    with pytest.raises(ConfigError) as caught:
        Tracker(TrackingConfig(uri=uri, experiment="t"), PARAMS, tmp_path)
    assert time.monotonic() - started < 10
    assert caught.value.key == "tracking.uri" and uri in str(caught.value) and "/health" in str(caught.value)


def test_a_stage_with_an_unreachable_server_stops_in_seconds_with_one_line(project_root, tmp_path):
    """Before: MLflow retried for 4.5 minutes, then printed a 144-line traceback."""
    from ippal.config.compose import to_yaml
    from tests.conftest import compose_params

    uri = f"http://127.0.0.1:{_free_port()}"
    (tmp_path / "params.yaml").write_text(to_yaml(compose_params([f"tracking.uri={uri}"])))
    started = time.monotonic()
    result = subprocess.run(
        [sys.executable, str(project_root / "stages" / "evaluate.py"), "--params", "params.yaml"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(project_root / "src"), "MLFLOW_DISABLE_TELEMETRY": "true"},
    )
    assert result.returncode == 2, result.stderr[-2000:]
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "'tracking.uri'" in errors[0] and uri in errors[0], result.stderr[-2000:]
    assert "Traceback" not in result.stderr
    assert time.monotonic() - started < 60  # interpreter start and imports on a busy 2-core machine


def test_probe_accepts_a_live_server_health_answer(tmp_path):
    import http.server
    import threading

    class Health(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            self.send_response(200 if self.path == "/health" else 404)
            self.end_headers()
            self.wfile.write(b"OK")

        def log_message(self, *args):
            pass

    server = http.server.HTTPServer(("127.0.0.1", 0), Health)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        probe_server(f"http://127.0.0.1:{server.server_port}")
        with pytest.raises(ConfigError, match="HTTP 404"):
            probe_server(f"http://127.0.0.1:{server.server_port}/sub")
    finally:
        server.shutdown()
        server.server_close()


def test_experiments_are_marked_as_model_training(tmp_path):
    db = tmp_path / "mlflow.db"
    t = tracker(db)
    assert t.client.get_experiment(t.experiment_id).tags[EXPERIMENT_KIND_TAG] == EXPERIMENT_KIND
    old = t.client.create_experiment("before")  # made by an older ippal: no kind
    t2 = tracker(db, "before")
    assert t2.experiment_id == old
    assert t2.client.get_experiment(old).tags[EXPERIMENT_KIND_TAG] == EXPERIMENT_KIND


def test_the_parent_run_follows_its_steps(tmp_path):
    db = tmp_path / "mlflow.db"
    t = tracker(db)
    status = lambda: t.client.get_run(t.parent_id).info.status  # noqa: E731
    assert status() == "RUNNING"
    with pytest.raises(IppalError), t.step("mission@0"):
        raise IppalError("bad input")
    assert status() == "FAILED"
    with tracked_step(PARAMS, tmp_path, "mission@0", tracker=tracker(db)):
        assert status() == "RUNNING", "a retried experiment runs again"
    t.end_parent()
    assert status() == "FINISHED"
