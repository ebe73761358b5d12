"""Deterministic JSON: sorted keys, fixed float formatting, no timestamps, so outputs are byte-stable."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ippal.core.atomic import atomic_write_text
from ippal.core.errors import DataError


def _to_builtin(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _to_builtin(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_to_builtin(v) for v in value]
    if isinstance(value, np.ndarray):
        return _to_builtin(value.tolist())
    if isinstance(value, np.generic):
        return _to_builtin(value.item())
    if isinstance(value, float):
        if not math.isfinite(value):
            return None
        return round(value, 10)
    if isinstance(value, Path):
        return value.as_posix()
    return value


def dumps(value: Any) -> str:
    """Serialise ``value`` (dicts, lists, NumPy scalars/arrays, paths) to stable, indented JSON."""
    return json.dumps(_to_builtin(value), indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def write_json(path: str | os.PathLike[str], value: Any) -> None:
    """Write ``value`` as deterministic JSON, atomically."""
    atomic_write_text(path, dumps(value))


def read_json(path: str | os.PathLike[str]) -> Any:
    """Read a JSON file; a missing or malformed file raises :class:`DataError` naming it."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DataError(path, "file not found (was the stage that writes it run?)") from None
    except OSError as exc:
        raise DataError(path, f"cannot read: {exc.strerror}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataError(path, f"not valid JSON ({exc.msg} at line {exc.lineno})") from None
