"""Atomic outputs: a stage writes into a temporary sibling and renames it into place at the end.

An interrupted or failed stage therefore never leaves a half-written output that DVC (or the next
stage) could mistake for a result; re-running the stage starts from scratch and gives the same bytes.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_output_dir(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield an empty temporary directory that replaces ``target`` when the block succeeds.

    The temporary directory is created next to ``target`` (same file system, so the final rename is
    atomic). On an exception it is deleted and ``target`` is left untouched.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.parent))
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp creates 0700; outputs should look like normal folders
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if target.exists() or target.is_symlink():
        old = target.with_name(f".{target.name}.old-{os.getpid()}")
        if old.exists():
            shutil.rmtree(old, ignore_errors=True)
        target.rename(old)
        tmp.rename(target)
        shutil.rmtree(old, ignore_errors=True)
    else:
        tmp.rename(target)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and an atomic rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-", dir=path.parent)
    os.chmod(tmp, 0o666 & ~_umask())
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


TEMPORARY_MARKERS = (".tmp-", ".old-")
"""Infixes of the temporaries written here: ``.<name>.tmp-<random>`` and ``.<name>.old-<pid>``.

``.dvcignore`` lists the same patterns, so that a leftover never enters a DVC hash."""


def is_temporary(name: str, target_name: str | None = None) -> bool:
    """Whether ``name`` is a temporary of this module (of the output ``target_name``, if given)."""
    if target_name is not None:
        return any(name.startswith(f".{target_name}{marker}") for marker in TEMPORARY_MARKERS)
    return name.startswith(".") and any(marker in name for marker in TEMPORARY_MARKERS)


def clean_stale_temporaries(parent: str | os.PathLike[str], names: Iterable[str] | None = None) -> list[Path]:
    """Remove temporaries that a killed stage left in ``parent``; returns what was removed.

    With ``names``, only the temporaries of those outputs (``.<name>.tmp-*``, ``.<name>.old-*``) go,
    so that a stage never touches the temporaries of another stage writing next to it.
    """
    parent = Path(parent)
    if not parent.is_dir():
        return []
    wanted: list[str | None] = [None] if names is None else list(names)
    removed = []
    for entry in sorted(parent.iterdir()):
        if not any(is_temporary(entry.name, name) for name in wanted):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            with contextlib.suppress(FileNotFoundError):
                entry.unlink()
        removed.append(entry)
    return removed
