"""The progress-bar policy, the progress bar / periodic log lines, and the entry points' log set-up."""

from __future__ import annotations

import io
import logging
import re
import sys
import time

import pytest

from ippal.core import logs
from ippal.core.progress import PROGRESS_ENV, Progress, progress_enabled


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_policy_env_overrides_pytest_and_tty(monkeypatch):
    monkeypatch.setattr(sys, "stderr", _Tty())
    monkeypatch.delenv(PROGRESS_ENV, raising=False)
    assert not progress_enabled(), "under pytest: no bars, even on a terminal"
    monkeypatch.delenv("PYTEST_CURRENT_TEST")
    assert progress_enabled(), "stderr is a terminal"
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert not progress_enabled(), "stderr is a file or pipe"
    for value, expected in (("1", True), ("true", True), ("0", False), ("off", False)):
        monkeypatch.setenv(PROGRESS_ENV, value)
        assert progress_enabled() is expected, value
    monkeypatch.setattr(sys, "stderr", _Tty())
    monkeypatch.setenv(PROGRESS_ENV, "0")
    assert not progress_enabled(), "IPPAL_PROGRESS=0 wins over a terminal"
    monkeypatch.setenv("PYTEST_CURRENT_TEST", "x")
    monkeypatch.setenv(PROGRESS_ENV, "1")
    assert progress_enabled(), "IPPAL_PROGRESS=1 wins over pytest"


def test_unknown_progress_value_is_ignored_with_a_warning(monkeypatch, caplog):
    monkeypatch.setenv(PROGRESS_ENV, "maybe")
    monkeypatch.setattr(sys, "stderr", _Tty())
    monkeypatch.delenv("PYTEST_CURRENT_TEST")
    with caplog.at_level(logging.WARNING, logger="ippal"):
        assert progress_enabled()
    assert "IPPAL_PROGRESS='maybe': expected 1 or 0" in caplog.text


def test_bar_goes_to_stderr_only_when_enabled(capfd):
    logger = logging.getLogger("ippal.test")
    for enabled in (True, False):
        with Progress(10, "demo", logger, unit="s", every_s=None, enabled=enabled) as progress:
            for k in range(10):
                progress.update(k, images=k)
            time.sleep(0.15)  # tqdm redraws at most every 0.1 s
            progress.update(10, images=10)
        out, err = capfd.readouterr()
        assert out == ""
        if enabled:
            assert "demo: 100%" in err and "10/10 s" in err and "images=10" in err
        else:
            assert err == ""


def test_periodic_lines_when_no_bar_is_drawn(caplog):
    logger = logging.getLogger("ippal.test")
    with caplog.at_level(logging.INFO, logger="ippal"):
        with Progress(8, "work", logger, unit="steps", every_s=0.0, enabled=False) as progress:
            progress.update(2, loss="0.5")
            progress.update(4)
        with Progress(8, "quiet", logger, every_s=None, enabled=False) as progress:
            progress.update(8)
        with Progress(100, "hourly", logger, every_s=3600.0, enabled=False) as progress:
            progress.update(50)
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 2, lines
    assert lines[0].startswith("work: 2 of 8 steps (25%), loss 0.5, ")
    assert lines[1].startswith("work: 4 of 8 steps (50%), loss 0.5, ")


def test_log_lines_are_written_above_a_bar(capfd):
    """While a bar is drawn, console log records go through tqdm (the bar is redrawn below them)."""
    root = logging.getLogger()
    handler = logging.StreamHandler(sys.stderr)
    root.addHandler(handler)
    logger = logging.getLogger("ippal.test")
    try:
        with Progress(4, "drawn", logger, every_s=None, enabled=True) as progress:
            assert handler not in root.handlers, "console handler replaced while the bar is shown"
            progress.update(1)
            logger.warning("a message")
        assert handler in root.handlers, "and restored afterwards"
    finally:
        root.removeHandler(handler)
    err = capfd.readouterr().err
    assert "a message\n" in err and "drawn:" in err


def test_resolve_level(monkeypatch, caplog):
    monkeypatch.delenv(logs.LEVEL_ENV, raising=False)
    assert logs.resolve_level() == logging.INFO
    monkeypatch.setenv(logs.LEVEL_ENV, "debug")
    assert logs.resolve_level() == logging.DEBUG
    monkeypatch.setenv(logs.LEVEL_ENV, "warn")
    assert logs.resolve_level() == logging.WARNING
    assert logs.resolve_level("ERROR") == logging.ERROR, "an explicit level wins over the environment"
    monkeypatch.setenv(logs.LEVEL_ENV, "LOUD")
    with caplog.at_level(logging.WARNING, logger="ippal"):
        assert logs.resolve_level() == logging.INFO
    assert "IPPAL_LOG_LEVEL='LOUD' is not a log level (expected one of DEBUG, INFO" in caplog.text


@pytest.fixture
def restore_logging():
    root, ippal, mlflow = logging.getLogger(), logging.getLogger("ippal"), logging.getLogger("mlflow")
    saved = root.handlers[:], root.level, ippal.level, mlflow.level
    yield
    root.handlers[:], root.level = saved[0], saved[1]
    ippal.setLevel(saved[2])
    mlflow.setLevel(saved[3])


def test_configure_logging_format_and_levels(restore_logging, capsys, monkeypatch):
    monkeypatch.delenv(logs.LEVEL_ENV, raising=False)
    assert logs.configure_logging() == logging.INFO
    logs.configure_logging()  # a second call replaces the handler instead of adding one
    logging.getLogger("ippal.pipeline.mission").info("mission 3: 24 images")
    logging.getLogger("ippal.pipeline.cli").error("data/world: world folder not found")
    logging.getLogger("ippal.x").debug("hidden at INFO")
    logging.getLogger("mlflow.store").info("Creating initial MLflow database tables...")
    logging.getLogger("someone.else").info("third-party INFO is hidden")
    logging.getLogger("someone.else").warning("third-party warnings are shown")
    err = capsys.readouterr().err
    assert err.splitlines() == [
        "mission 3: 24 images",
        "error: data/world: world folder not found",
        "warning: third-party warnings are shown",
    ]
    logs.configure_logging("WARNING")
    logging.getLogger("ippal.pipeline.mission").info("mission 4")
    assert capsys.readouterr().err == ""


def test_console_formatter_places_the_level_prefix_inside_a_format():
    """Sweep jobs (conf/sweep.yaml) put the time and job number before the level prefix."""
    formatter = logs.ConsoleFormatter("[%(asctime)s #3] %(levelprefix)s%(message)s", "%H:%M")
    for level, prefix in ((logging.INFO, ""), (logging.WARNING, "warning: "), (logging.ERROR, "error: ")):
        record = logging.LogRecord("ippal.x", level, __file__, 1, "job %s failed", ("a",), None)
        assert re.fullmatch(rf"\[\d\d:\d\d #3\] {prefix}job a failed", formatter.format(record))
