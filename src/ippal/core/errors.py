"""Error types whose messages are meant for the person running an experiment.

Every error raised on bad input names *where* the problem is (a file, a config key), *what* was found
and *what* was expected. Stage entry points catch :class:`IppalError` and print the message without a
traceback (see :func:`ippal.pipeline.cli.run_stage`).
"""

from __future__ import annotations

from typing import Any


class IppalError(Exception):
    """Base class of all errors that report a problem with the user's input or data."""


class ConfigError(IppalError):
    """A configuration value is missing, has the wrong type or lies outside its allowed range."""

    def __init__(self, key: str, value: Any, expected: str, source: str | None = None) -> None:
        where = f"{source}: " if source else ""
        super().__init__(f"{where}config key '{key}' = {value!r}: expected {expected}")
        self.key = key
        self.value = value
        self.expected = expected


class DataError(IppalError):
    """An input file is missing, unreadable or inconsistent with the configuration."""

    def __init__(self, path: object, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path = path
        self.problem = problem
