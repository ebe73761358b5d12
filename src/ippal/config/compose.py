"""Compose ``conf/`` with Hydra into the experiment config, and write it to ``params.yaml``.

``params.yaml`` is generated, never hand-edited: ``ippal compose [overrides...]`` rewrites it, and
``dvc exp run -S key=value`` does the same through DVC's Hydra integration.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from ippal.config.resolvers import register_resolvers
from ippal.config.root import find_project_root
from ippal.core.atomic import atomic_write_text
from ippal.core.errors import ConfigError, IppalError

HEADER = (
    "# GENERATED from conf/ by `ippal compose` (or `dvc exp run -S ...`). Do not edit by hand:\n"
    "# change conf/ or pass overrides, then compose again.\n"
)


def compose(
    overrides: Sequence[str] = (),
    config_dir: Path | None = None,
    config_name: str = "config",
    validate: bool = True,
) -> DictConfig:
    """Compose the experiment config (resolved) from ``conf/`` with Hydra override strings.

    With ``validate`` (the default) the result is checked completely against the typed tree
    (:func:`ippal.schema.validate_experiment`): unknown keys, types, ranges, the planner and the
    acquisition function built. Every problem is a :class:`ConfigError` naming the full key.
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from ippal.schema import register, validate_experiment  # the tree aggregates higher rooms

    register_resolvers()
    register()
    config_dir = (config_dir or find_project_root() / "conf").resolve()
    try:
        with initialize_config_dir(str(config_dir), version_base="1.3"):
            cfg = hydra_compose(config_name=config_name, overrides=list(overrides))
        OmegaConf.resolve(cfg)
    except (HydraException, OmegaConfBaseException) as exc:
        raise composition_error(exc, overrides, config_dir) from None
    except (AttributeError, AssertionError) as exc:
        # OmegaConf cannot merge an override into a typed section that is null (e.g. evaluation.inference);
        # the enclosing section given whole merges.
        suspects = [o for o in overrides if "." in o.split("=", 1)[0]]
        full_key = getattr(exc, "full_key", None)
        if not suspects:
            raise
        raise ConfigError(
            "overrides",
            suspects,
            f"overrides of sections that are set{f' ({full_key!r} is null)' if full_key else ''}: a section that "
            "is null by default (evaluation.inference) takes its enclosing section whole, e.g. "
            "'evaluation={inference: {method: deterministic}}', or a value in an experiment preset",
        ) from None
    if validate:
        validate_experiment(cfg, sweep=config_name == "sweep")
    return cfg


def composition_error(exc: Exception, overrides: Sequence[str], config_dir: Path) -> ConfigError:
    """A Hydra/OmegaConf composition failure as a :class:`ConfigError` naming the key where known."""
    from ippal.config.structured import expected_type
    from ippal.config.targets import available_choices

    causes: list[BaseException] = []
    cause: BaseException | None = exc
    while cause is not None and cause not in causes:
        causes.append(cause)
        cause = cause.__cause__ or cause.__context__
    for cause in causes:
        if isinstance(cause, ConfigError):  # raised by a resolver (e.g. num_missions < 1)
            return cause
    for cause in causes:
        key = getattr(cause, "full_key", None)
        if key:
            message = expected_type(str(getattr(cause, "msg", None) or cause).splitlines()[0])
            value = next(
                (o.split("=", 1)[1] for o in overrides if o.lstrip("+~").split("=", 1)[0].startswith(str(key))), None
            )
            if "not in struct" in message or "not in '" in message or "Could not append" in message:
                message = f"a known key (no such key in the schema: {message})"
            return ConfigError(str(key), value, message)
    text = str(exc)
    if "target/" in text:
        groups = ", ".join(f"conf/{g}/: {', '.join(available_choices(g))}" for g in ("planner", "acquisition", "model"))
        text += f" (a target class path that exists; choices in {groups})"
    return ConfigError("overrides", list(overrides), f"a valid composition of {config_dir}: {text}")


def to_yaml(cfg: DictConfig) -> str:
    return HEADER + OmegaConf.to_yaml(cfg, sort_keys=False)


def write_params(path: Path, overrides: Sequence[str] = (), config_dir: Path | None = None) -> DictConfig:
    """Compose and write ``path`` atomically, refusing while DVC runs in the repository holding it."""
    cfg = compose(overrides, config_dir)
    with dvc_lock_free(Path(path).resolve().parent):
        atomic_write_text(path, to_yaml(cfg))
    return cfg


DVC_RUNNING = (
    "DVC is running in {root} (it holds .dvc/tmp/lock): params.yaml was not changed. Wait for "
    "`dvc repro` / `dvc exp run` to finish and compose again (DVC records params.yaml as it is when "
    "each stage ends, so changing it under a running pipeline makes dvc.lock lie)"
)


@contextlib.contextmanager
def dvc_lock_free(root: Path) -> Iterator[None]:
    """Hold DVC's repository lock (``.dvc/tmp/lock``, zc.lockfile as DVC takes it) for the block.

    Raises :class:`IppalError` at once if DVC holds it. Holding it while writing keeps DVC from
    starting half-way through (DVC retries its lock for a few seconds before giving up).
    """
    if not (root / ".dvc").is_dir():
        yield
        return
    try:
        import zc.lockfile
    except ImportError:  # DVC not installed: nothing can hold its lock
        yield
        return
    lock_path = root / ".dvc" / "tmp" / "lock"
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    if lock_path.exists() and lock_path.stat().st_nlink > 1:  # core.hardlink_lock: flufl's hard-linked claim
        raise IppalError(DVC_RUNNING.format(root=root))
    try:
        lock = zc.lockfile.LockFile(str(lock_path))
    except zc.lockfile.LockError:
        raise IppalError(DVC_RUNNING.format(root=root)) from None
    try:
        yield
    finally:
        lock.close()
