"""Typed config sections: dataclasses filled from an OmegaConf/dict node with precise error messages.

``from_config(CameraConfig, params.uav, "uav")`` checks every field's type (int, float, bool, str,
``Literal``, fixed-length tuples, lists, nested dataclasses, optionals), rejects unknown keys, and
raises :class:`~ippal.core.errors.ConfigError` naming the full key, the value and what was expected.
Range checks live in each dataclass's ``__post_init__`` via :func:`check`.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from typing import Any, Literal, TypeVar, get_args, get_origin

from ippal.core.errors import ConfigError

T = TypeVar("T")

_PREFIX = "__ippal_config_prefix__"


def check(condition: bool, obj: object, field: str, expected: str) -> None:
    """Raise a :class:`ConfigError` for ``obj.field`` unless ``condition`` holds."""
    if not condition:
        prefix = getattr(obj, _PREFIX, "")
        key = f"{prefix}.{field}" if prefix else field
        raise ConfigError(key, getattr(obj, field, None), expected)


def to_plain(node: Any) -> Any:
    """OmegaConf containers -> plain dicts/lists (resolving interpolations); other values unchanged."""
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf
    except ImportError:  # pragma: no cover - omegaconf is a dependency
        return node
    if isinstance(node, (DictConfig, ListConfig)):
        return OmegaConf.to_container(node, resolve=True)
    return node


def from_config(cls: type[T], node: Any, key: str) -> T:
    """Build dataclass ``cls`` from mapping ``node`` found at config key ``key``."""
    data = to_plain(node)
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(key, data, f"a mapping with keys {[f.name for f in dataclasses.fields(cls)]}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{key}.{unknown[0]}", data[unknown[0]], f"one of the known keys {sorted(fields)}")
    kwargs = {}
    for name, field in fields.items():
        if name in data:
            kwargs[name] = _convert(data[name], hints[name], f"{key}.{name}")
        elif field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{key}.{name}", None, f"{_describe(hints[name])} (key missing)")
    obj = cls.__new__(cls)
    object.__setattr__(obj, _PREFIX, key)
    obj.__init__(**kwargs)  # type: ignore[misc]
    return obj


def _convert(value: Any, hint: Any, key: str) -> Any:
    origin = get_origin(hint)
    args = get_args(hint)
    if hint is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, key)
            except ConfigError as exc:
                errors.append(exc)
        raise ConfigError(key, value, _describe(hint))
    if origin is Literal:
        if value in args:
            return value
        raise ConfigError(key, value, f"one of {list(args)}")
    if dataclasses.is_dataclass(hint):
        return from_config(hint, value, key)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(key, value, _describe(hint))
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(key, value, f"{len(args)} values ({_describe(hint)})")
        return tuple(_convert(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args, strict=True)))
    if origin is list:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(key, value, _describe(hint))
        return [_convert(v, args[0], f"{key}[{i}]") for i, v in enumerate(value)] if args else list(value)
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(key, value, "a mapping")
        return {k: _convert(v, args[1], f"{key}.{k}") for k, v in value.items()} if args else dict(value)
    if hint is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(key, value, "true or false")
    if hint is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
        raise ConfigError(key, value, "an integer")
    if hint is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise ConfigError(key, value, "a number")
    if hint is str:
        if isinstance(value, str):
            return value
        raise ConfigError(key, value, "a string")
    return value


def _describe(hint: Any) -> str:
    origin, args = get_origin(hint), get_args(hint)
    if origin is Literal:
        return f"one of {list(args)}"
    if origin is tuple:
        return (
            "a list ["
            + ", ".join(_describe(a) for a in args if a is not Ellipsis)
            + (", ...]" if Ellipsis in args else "]")
        )
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in args if a is not type(None)) + (
            " (or null)" if type(None) in args else ""
        )
    if origin is list:
        return f"a list of {_describe(args[0])}" if args else "a list"
    return {int: "an integer", float: "a number", str: "a string", bool: "true or false"}.get(
        hint, getattr(hint, "__name__", str(hint))
    )
