"""Local servers for slow tests: a free 127.0.0.1 port, an ``mlflow server``, a Label Studio server; always stopped."""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on at the moment of the call."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until_healthy(
    server: subprocess.Popen, uri: str, timeout_s: float, name: str, log: Path | None = None
) -> None:
    """Poll ``uri``/health until it answers 200; fail if ``server`` exits or ``timeout_s`` passes (with
    the tail of ``log`` in the message, when given)."""

    def tail() -> str:
        return f": {log.read_text(errors='replace')[-3000:]}" if log is not None and log.exists() else ""

    deadline = time.time() + timeout_s
    while True:
        assert server.poll() is None, f"{name} exited{tail()}"
        try:
            with urllib.request.urlopen(uri + "/health", timeout=2) as response:
                if response.status == 200:
                    return
        except OSError:
            pass
        assert time.time() < deadline, f"{name} did not answer /health{tail()}"
        time.sleep(0.5)


def stop_server(server: subprocess.Popen) -> None:
    """Stop ``server``'s process group (SIGTERM, SIGKILL after 20 s)."""
    os.killpg(server.pid, 15)
    try:
        server.wait(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(server.pid, 9)
        server.wait()


@contextlib.contextmanager
def mlflow_server(database: Path, port: int, artifacts: Path | None = None) -> Iterator[str]:
    """``mlflow server`` on 127.0.0.1:``port`` over ``database``; stopped on exit, also on failure.

    Artifacts logged through the server go to ``artifacts`` (default: ``mlartifacts/`` beside the
    database, not into the folder the tests run from). Yields the server's ``http://`` address.
    """
    env = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true", "DO_NOT_TRACK": "true"}
    command = [sys.executable, "-m", "mlflow", "server", "--backend-store-uri", f"sqlite:///{database}"]
    command += ["--artifacts-destination", str(artifacts or database.parent / "mlartifacts")]
    server = subprocess.Popen(
        [*command, "--host", "127.0.0.1", "--port", str(port), "--workers", "1"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )
    uri = f"http://127.0.0.1:{port}"
    try:
        wait_until_healthy(server, uri, 180, "mlflow server")
        yield uri
    finally:
        stop_server(server)  # the server and its uvicorn worker


LABEL_STUDIO_ENV = "IPPAL_LABEL_STUDIO"
"""Environment variable naming the ``label-studio`` executable (else it is looked up on ``PATH``)."""


def label_studio_executable() -> Path | None:
    """The ``label-studio`` executable: ``$IPPAL_LABEL_STUDIO``, else on ``PATH``; None if there is none."""
    import shutil

    named = os.environ.get(LABEL_STUDIO_ENV)
    if named:
        return Path(named) if Path(named).is_file() else None
    found = shutil.which("label-studio")
    return Path(found) if found else None


@contextlib.contextmanager
def label_studio_server(executable: Path, data_dir: Path, port: int, token: str) -> Iterator[str]:
    """``label-studio start`` on 127.0.0.1:``port`` with its SQLite database in ``data_dir``; stopped on exit.

    Offline: no version check against PyPI, no Sentry, no analytics, no browser. One user whose legacy
    API token is ``token``. Yields the server's ``http://`` address.
    """
    env = {
        **os.environ,
        "LATEST_VERSION_CHECK": "false",
        "SENTRY_DSN": "",
        "FRONTEND_SENTRY_DSN": "",
        "COLLECT_ANALYTICS": "false",
        "LABEL_STUDIO_BASE_DATA_DIR": str(data_dir),
        "OMP_NUM_THREADS": "1",
    }
    command = [str(executable), "start", "--data-dir", str(data_dir), "--internal-host", "127.0.0.1"]
    command += ["--port", str(port), "--no-browser", "--username", "ippal@example.com", "--password", "ippal-test"]
    command += ["--user-token", token, "--enable-legacy-api-token"]
    log = (data_dir / "server.log").open("wb")
    server = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    uri = f"http://127.0.0.1:{port}"
    try:
        # the first start migrates a new SQLite database (about a minute on 2 cores)
        wait_until_healthy(server, uri, 300, "label-studio", data_dir / "server.log")
        yield uri
    finally:
        stop_server(server)
        log.close()
