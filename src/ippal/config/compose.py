"""Compose ``conf/`` with Hydra into the experiment config, and write it to ``params.yaml``.

``params.yaml`` is generated, never hand-edited: ``ippal compose [overrides...]`` rewrites it, and
``dvc exp run -S key=value`` does the same through DVC's Hydra integration.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from ippal.config.resolvers import register_resolvers
from ippal.core.atomic import atomic_write_text
from ippal.core.errors import ConfigError, IppalError

HEADER = (
    "# GENERATED from conf/ by `ippal compose` (or `dvc exp run -S ...`). Do not edit by hand:\n"
    "# change conf/ or pass overrides, then compose again.\n"
)


def find_project_root(start: Path | None = None) -> Path:
    """The project root: ``$IPPAL_ROOT`` or the nearest parent holding ``conf/config.yaml``."""
    env = os.environ.get("IPPAL_ROOT")
    if env:
        return Path(env).resolve()
    here = (start or Path.cwd()).resolve()
    for candidate in (here, *here.parents):
        if (candidate / "conf" / "config.yaml").is_file():
            return candidate
    raise IppalError(f"no conf/config.yaml found in {here} or its parents; run from the project root or set IPPAL_ROOT")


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
    if validate:
        validate_experiment(cfg, sweep=config_name == "sweep")
    return cfg


def composition_error(exc: Exception, overrides: Sequence[str], config_dir: Path) -> ConfigError:
    """A Hydra/OmegaConf composition failure as a :class:`ConfigError` naming the key where known."""
    from ippal.config.targets import available_choices

    for cause in (exc, exc.__cause__, exc.__context__):
        key = getattr(cause, "full_key", None)
        if key:
            message = str(getattr(cause, "msg", None) or cause).splitlines()[0]
            value = next((o.split("=", 1)[1] for o in overrides if o.lstrip("+~").split("=", 1)[0] == key), None)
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
    cfg = compose(overrides, config_dir)
    atomic_write_text(path, to_yaml(cfg))
    return cfg
