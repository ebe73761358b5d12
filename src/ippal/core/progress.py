"""Progress of long loops: a tqdm bar on stderr where someone watches, log lines where nobody does.

:func:`progress_enabled` is the one policy for bars (missions, training, sweep jobs all ask it):

* ``IPPAL_PROGRESS=1`` shows bars, ``IPPAL_PROGRESS=0`` hides them;
* otherwise bars are hidden under pytest and shown when stderr is a terminal.

:class:`Progress` draws the bar (when enabled) and, for loops given ``every_s``, logs an INFO line at
most every ``every_s`` seconds whether or not a bar is shown, so that a log that is not a terminal
(a sweep job's log file, CI, ``dvc repro > log``) is never silent for minutes. While a bar is shown,
log records to the console are written through tqdm, above the bar, instead of breaking it.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import time
from collections.abc import Callable
from types import TracebackType
from typing import Any

PROGRESS_ENV = "IPPAL_PROGRESS"
HEARTBEAT_S = 60.0
"""Default interval of the progress log lines of long loops (seconds)."""

_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}
log = logging.getLogger(__name__)


def progress_enabled() -> bool:
    """Whether progress bars are drawn: ``$IPPAL_PROGRESS`` if set, else not under pytest, else
    whether stderr is a terminal. An unrecognised value counts as unset (with a warning)."""
    value = os.environ.get(PROGRESS_ENV, "").strip().lower()
    if value in _TRUE:
        return True
    if value in _FALSE:
        return False
    if value:
        log.warning("%s=%r: expected 1 or 0 (ignored)", PROGRESS_ENV, os.environ[PROGRESS_ENV])
    if "PYTEST_CURRENT_TEST" in os.environ:
        return False
    stream = sys.stderr
    return bool(stream is not None and hasattr(stream, "isatty") and stream.isatty())


def _minutes(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


class Progress:
    """Progress of one loop towards ``total`` (in ``unit``), as a bar and/or periodic INFO lines.

    Args:
        total: the amount of work (e.g. seconds of flight budget, optimiser steps, pipeline steps).
        desc: what is progressing; the bar's label and the start of every log line.
        logger: where the periodic lines go.
        unit: the unit of ``total`` in the bar and the log lines.
        every_s: interval of the periodic INFO lines; None: no lines (the loop logs its own).
        enabled: draw a bar; None asks :func:`progress_enabled`.
        leave: keep the finished bar on screen (outer loops) instead of clearing it (inner loops).
        line: formats a log line from (done, total, postfix); by default "desc: 3 of 7 unit (43%), ...".
        refresh_s: least time between two redraws of the bar (tqdm's ``mininterval``).

    Use as a context manager; :meth:`update` takes the absolute amount done.
    """

    def __init__(
        self,
        total: float,
        desc: str,
        logger: logging.Logger,
        unit: str = "it",
        every_s: float | None = HEARTBEAT_S,
        enabled: bool | None = None,
        leave: bool = False,
        line: Callable[[float, float, dict[str, Any]], str] | None = None,
        refresh_s: float = 0.1,
    ) -> None:
        self.total = float(total)
        self.desc = desc
        self.logger = logger
        self.unit = unit
        self.every_s = every_s
        self.enabled = progress_enabled() if enabled is None else enabled
        self.leave = leave
        self.line = line
        self.refresh_s = float(refresh_s)
        self.done = 0.0
        self.postfix: dict[str, Any] = {}
        self.started = time.monotonic()
        self._last_line = self.started
        self._bar: Any = None
        self._redirect: contextlib.ExitStack | None = None

    def __enter__(self) -> Progress:
        if self.enabled:
            from tqdm import tqdm
            from tqdm.contrib.logging import logging_redirect_tqdm

            self._redirect = contextlib.ExitStack()
            self._redirect.enter_context(logging_redirect_tqdm(loggers=[logging.getLogger()]))
            self._bar = tqdm(
                total=self.total,
                desc=self.desc,
                unit=self.unit,
                file=sys.stderr,
                leave=self.leave,
                dynamic_ncols=True,
                mininterval=self.refresh_s,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} " + self.unit + " "
                "[{elapsed}<{remaining}{postfix}]",
            )
        return self

    def update(self, done: float, **postfix: Any) -> None:
        """Record that ``done`` (absolute, in ``unit``) is done; ``postfix`` items show after the bar."""
        self.done = float(done)
        if postfix:
            self.postfix.update(postfix)
        if self._bar is not None:
            if postfix:
                self._bar.set_postfix(self.postfix, refresh=False)
            self._bar.update(self.done - self._bar.n)
        now = time.monotonic()
        if self.every_s is not None and now - self._last_line >= self.every_s:
            self._last_line = now
            self.logger.info(self.format_line())

    def format_line(self) -> str:
        """The periodic log line: the caller's format, or "desc: 3 of 7 unit (43%), k=v, ..., 2.0 min"."""
        if self.line is not None:
            text = self.line(self.done, self.total, self.postfix)
        else:
            share = 100.0 * self.done / self.total if self.total > 0 else 100.0
            items = "".join(f", {k} {v}" for k, v in self.postfix.items())
            text = f"{self.desc}: {self.done:.0f} of {self.total:.0f} {self.unit} ({share:.0f}%){items}"
        return f"{text}, {_minutes(time.monotonic() - self.started)}"

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if self._redirect is not None:
            self._redirect.close()
            self._redirect = None

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
