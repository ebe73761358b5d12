"""Logging set-up for the entry points; library modules only create loggers.

Every module logs through ``logging.getLogger(__name__)`` (all under the ``ippal`` logger) and never
adds handlers. The entry points configure output once:

* stage scripts (through :func:`ippal.pipeline.cli.run_stage`), the ``ippal`` command and
  ``python -m ippal.report.sweep`` call :func:`configure_logging`: one handler on stderr, ippal's
  messages at ``IPPAL_LOG_LEVEL`` (default INFO), other libraries' at WARNING;
* sweep jobs are configured by Hydra (``hydra.job_logging`` in ``conf/sweep.yaml``: the console and
  ``<job>/sweep.log``); the job calls :func:`set_levels` only.

The stderr format keeps stage output as it always looked: an INFO record is its bare message
(``mission 3: 24 images, 598 of 600 s, ...``), other levels are prefixed (``error: ...``,
``warning: ...``; ``debug: <logger>: ...``).
"""

from __future__ import annotations

import logging
import os
import sys

LEVEL_ENV = "IPPAL_LOG_LEVEL"
LEVELS = ("DEBUG", "INFO", "WARNING", "ERROR", "CRITICAL")
NOISY_LOGGERS = ("alembic", "mlflow", "urllib3", "git", "matplotlib", "PIL", "numexpr", "fsspec", "filelock")
"""Libraries that log at INFO (MLflow's database migrations through alembic, MLflow's run links,
NumExpr's thread count, ...) or configure their own handlers (``mlflow``): kept at WARNING.
Lightning's loggers are quieted where Lightning is imported (:mod:`ippal.learning.training`)."""

_HANDLER_MARK = "_ippal_handler"
log = logging.getLogger(__name__)


class ConsoleFormatter(logging.Formatter):
    """INFO records as bare messages, others prefixed with their level (DEBUG also with the logger).

    The prefix is the record attribute ``levelprefix`` (``""``, ``"warning: "``, ...), so a format can
    place it: the default is ``%(levelprefix)s%(message)s``; sweep jobs add the time and job number.
    """

    def __init__(self, fmt: str = "%(levelprefix)s%(message)s", datefmt: str | None = None) -> None:
        super().__init__(fmt, datefmt)

    def format(self, record: logging.LogRecord) -> str:
        if record.levelno == logging.INFO:
            record.levelprefix = ""
        elif record.levelno < logging.INFO:
            record.levelprefix = f"debug: {record.name}: "
        else:
            record.levelprefix = f"{record.levelname.lower()}: "
        return super().format(record)


def resolve_level(level: int | str | None = None) -> int:
    """``level`` if given, else ``$IPPAL_LOG_LEVEL``, else INFO (a level name or number).

    An unknown name in the environment is not worth failing an experiment for: it falls back to INFO
    with a warning naming the variable, the value and the accepted names.
    """
    source = "level"
    if level is None:
        level, source = os.environ.get(LEVEL_ENV, "").strip() or "INFO", LEVEL_ENV
    if isinstance(level, int):
        return level
    name = level.strip().upper()
    if name.isdigit():
        return int(name)
    if name == "WARN":
        name = "WARNING"
    if name not in LEVELS:
        log.warning("%s=%r is not a log level (expected one of %s); using INFO", source, level, ", ".join(LEVELS))
        return logging.INFO
    return int(getattr(logging, name))


def set_levels(level: int | str | None = None) -> int:
    """Set the ``ippal`` loggers' level (see :func:`resolve_level`) and quiet noisy libraries; the level."""
    resolved = resolve_level(level)
    logging.getLogger("ippal").setLevel(resolved)
    os.environ.setdefault("MLFLOW_LOGGING_LEVEL", "WARNING")  # MLflow re-sets its level on import
    for name in NOISY_LOGGERS:
        logging.getLogger(name).setLevel(logging.WARNING)
    return resolved


def configure_logging(level: int | str | None = None) -> int:
    """Configure output for an entry point: one stderr handler on the root logger (root at WARNING,
    ``ippal`` at ``level`` / ``$IPPAL_LOG_LEVEL`` / INFO). Calling it again replaces its handler.

    Returns the level of the ``ippal`` loggers.
    """
    root = logging.getLogger()
    for handler in list(root.handlers):
        if getattr(handler, _HANDLER_MARK, False):
            root.removeHandler(handler)
    handler = logging.StreamHandler(sys.stderr)
    setattr(handler, _HANDLER_MARK, True)
    handler.setFormatter(ConsoleFormatter())
    root.addHandler(handler)
    root.setLevel(logging.WARNING)
    return set_levels(level)
