"""``_target_`` config groups (planner, acquisition, model): import checks and ``hydra.utils.instantiate``.

A new planner, acquisition function or network is a module plus a YAML file in ``conf/<group>/``; its
constructor's signature is the schema (:func:`ippal.config.structured.signature_schema`). Errors name the
config key, list the parameters the target accepts, and list the choices available in ``conf/<group>/``
when the target cannot be imported.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ippal.core.errors import ConfigError

RESERVED = ("_target_", "name")


def available_choices(group: str, conf_dir: Path | None = None) -> list[str]:
    """Names of the YAML files in ``conf/<group>/`` (for error messages)."""
    try:
        from ippal.config.root import find_project_root

        folder = (conf_dir or find_project_root() / "conf") / group
    except Exception:
        return []
    return sorted(p.stem for p in folder.glob("*.yaml"))


def resolve_target(path: str, key: str, group: str, base: type | None = None) -> type:
    """Import the class named by ``path`` (``package.module.Class``)."""
    module_name, _, attr = str(path).rpartition(".")
    choices = available_choices(group)
    hint = f"; valid {group} choices: {', '.join(choices)}" if choices else ""
    try:
        target = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError, ValueError):
        raise ConfigError(f"{key}._target_", path, f"an importable class path{hint}") from None
    if base is not None and not (inspect.isclass(target) and issubclass(target, base)):
        raise ConfigError(f"{key}._target_", path, f"a subclass of {base.__name__}{hint}")
    return target


def split_kwargs(node: Mapping[str, Any], extra_reserved: tuple[str, ...] = ()) -> dict[str, Any]:
    """The constructor keyword arguments of a config node (all keys but the reserved ones)."""
    return {k: v for k, v in node.items() if k not in (*RESERVED, *extra_reserved)}


def check_kwargs(target: type, kwargs: Mapping[str, Any], key: str, runtime: tuple[str, ...] = ()) -> None:
    """Raise if ``kwargs`` has a key the constructor does not accept (or misses a required one)."""
    params = inspect.signature(target).parameters
    accepts_any = any(p.kind == inspect.Parameter.VAR_KEYWORD for p in params.values())
    accepted = [n for n in params if n not in ("self", *runtime)]
    for name in kwargs:
        if name not in params and not accepts_any:
            raise ConfigError(
                f"{key}.{name}", kwargs[name], f"one of the parameters of {target.__name__}: {', '.join(accepted)}"
            )
    for name, p in params.items():
        if name in ("self", *runtime) or p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
            continue
        if p.default is inspect.Parameter.empty and name not in kwargs:
            raise ConfigError(f"{key}.{name}", None, f"a value for the required parameter of {target.__name__}")


def instantiate(
    node: Mapping[str, Any],
    key: str,
    group: str,
    base: type | None = None,
    extra_reserved: tuple[str, ...] = (),
    **runtime: Any,
) -> Any:
    """Build the object described by ``node`` with ``hydra.utils.instantiate`` (plus ``runtime`` arguments).

    The target is imported and its parameters checked first, so that every problem is a
    :class:`ConfigError` naming the key (``planner.horizon``), never a Hydra traceback.
    """
    from hydra.errors import InstantiationException
    from hydra.utils import instantiate as hydra_instantiate

    from ippal.config.structured import to_plain

    node = to_plain(node)
    if not isinstance(node, Mapping) or "_target_" not in node:
        choices = available_choices(group)
        raise ConfigError(f"{key}._target_", None, f"a class path (choose one of conf/{group}/: {', '.join(choices)})")
    target = resolve_target(node["_target_"], key, group, base)
    kwargs = split_kwargs(node, extra_reserved)
    check_kwargs(target, kwargs, key, tuple(runtime))
    try:
        return hydra_instantiate({"_target_": node["_target_"], "_convert_": "all", **kwargs}, **runtime)
    except InstantiationException as exc:
        cause = exc.__cause__ or exc
        raise ConfigError(key, dict(kwargs), f"valid arguments for {target.__name__} ({cause})") from None
