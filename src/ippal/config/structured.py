"""Typed config sections as OmegaConf structured configs, built from the dataclasses that hold the defaults.

The section dataclasses (``MissionConfig``, ``CameraConfig``, ...) use precise annotations (``Literal``,
unions, fixed-length tuples) that OmegaConf cannot hold. :func:`schema_of` mirrors a dataclass, or the
keyword parameters of a constructor, as a dataclass OmegaConf understands (unsupported annotations
become ``Any``), with the *same* defaults: the dataclass field or the constructor's default is the only
home of each default, and Hydra's ConfigStore holds these mirrors (see :mod:`ippal.schema`).

:func:`build` turns a (composed, resolved) node into the real dataclass: OmegaConf checks keys and
types against the mirror, then the dataclass is constructed bottom-up so that the range checks of its
``__post_init__`` (:func:`ippal.config.schema.check`) report the full key. Every problem is a
:class:`~ippal.core.errors.ConfigError` naming the full key, the value and what was expected.
"""

from __future__ import annotations

import dataclasses
import inspect
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal, TypeVar, get_args, get_origin

from omegaconf import MISSING, DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ippal.config.schema import PREFIX_ATTR
from ippal.core.errors import ConfigError

T = TypeVar("T")

_MIRRORS: dict[type, type] = {}
_SCALARS = (int, float, bool, str)


def join(key: str, name: str | int) -> str:
    """``key.name`` (or ``name`` at the top level, ``key[i]`` for list items)."""
    if isinstance(name, int):
        return f"{key}[{name}]"
    return f"{key}.{name}" if key else str(name)


# --------------------------------------------------------------------------- mirrors for OmegaConf
def _omegaconf_type(hint: Any) -> Any:
    """The closest annotation OmegaConf supports (``Any`` where it supports none)."""
    origin, args = get_origin(hint), get_args(hint)
    if hint in _SCALARS or hint is Any:
        return hint
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        return schema_of(hint)
    if origin is Literal:
        return str if all(isinstance(a, str) for a in args) else Any
    if origin in (typing.Union, types.UnionType):
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1:
            inner = _omegaconf_type(rest[0])
            return Any if inner is Any else typing.Optional[inner]  # noqa: UP045 - OmegaConf needs Optional
        return Any
    if origin in (list, tuple, Sequence) or (isinstance(origin, type) and issubclass(origin, Sequence)):
        items = [a for a in args if a is not Ellipsis]
        inner = [_omegaconf_type(a) for a in items]
        item = inner[0] if inner and all(i == inner[0] for i in inner) else Any
        return typing.List[item]  # noqa: UP006 - OmegaConf needs typing.List
    if origin in (dict, Mapping):
        if len(args) == 2 and args[0] in (str, int):
            return typing.Dict[args[0], _omegaconf_type(args[1])]  # noqa: UP006
        return typing.Dict[str, Any]  # noqa: UP006
    return Any


def _mirror_value(value: Any) -> Any:
    """A default value as the mirror holds it (dataclass instances as mirror instances, tuples as lists)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        mirror = schema_of(type(value))
        return mirror(**{f.name: _mirror_value(getattr(value, f.name)) for f in dataclasses.fields(value) if f.init})
    if isinstance(value, tuple):
        return [_mirror_value(v) for v in value]
    if isinstance(value, list):
        return [_mirror_value(v) for v in value]
    if isinstance(value, dict):
        return {k: _mirror_value(v) for k, v in value.items()}
    return value


def _field(default: Any) -> dataclasses.Field:
    if default is dataclasses.MISSING or default is inspect.Parameter.empty:
        return dataclasses.field(default=MISSING)
    value = _mirror_value(default)
    if isinstance(value, (list, dict)) or dataclasses.is_dataclass(value):
        return dataclasses.field(default_factory=lambda v=value: _copy(v))
    return dataclasses.field(default=value)


def _copy(value: Any) -> Any:
    import copy

    return copy.deepcopy(value)


def schema_of(cls: type) -> type:
    """The OmegaConf structured-config mirror of dataclass ``cls`` (cached; same fields and defaults)."""
    if cls in _MIRRORS:
        return _MIRRORS[cls]
    hints = typing.get_type_hints(cls)
    fields = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        if f.default is not dataclasses.MISSING:
            default: Any = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = dataclasses.MISSING
        fields.append((f.name, _omegaconf_type(hints[f.name]), _field(default)))
    mirror = dataclasses.make_dataclass(cls.__name__, fields, kw_only=True)
    mirror.__doc__ = cls.__doc__
    publish(mirror, __name__, mirror_name(cls))
    _MIRRORS[cls] = mirror
    return mirror


def mirror_name(cls: type) -> str:
    """The module-level name of ``cls``'s mirror: its class path with ``__`` for dots."""
    return "mirror__" + f"{cls.__module__}.{cls.__qualname__}".replace(".", "__")


def publish(mirror: type, module: str, name: str) -> None:
    """Make ``mirror`` importable as ``module.name``, so that pickled configs refer to it.

    OmegaConf nodes keep their structured-config class; launchers (joblib, submitit) pickle the
    composed config into other processes, where the class is found by that name (see ``__getattr__``).
    """
    import sys

    mirror.__module__ = module
    mirror.__qualname__ = mirror.__name__ = name
    setattr(sys.modules[module], name, mirror)


def __getattr__(name: str) -> type:
    """Rebuild a mirror on first use in a fresh process (unpickling a config)."""
    if name.startswith("mirror__"):
        module, _, cls_name = name[len("mirror__") :].replace("__", ".").rpartition(".")
        import importlib

        return schema_of(getattr(importlib.import_module(module), cls_name))
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def signature_schema(
    target: Callable[..., Any],
    path: str,
    runtime: Sequence[str] = (),
    extra: Sequence[tuple[str, Any, Any]] = (),
    module: str | None = None,
    qualname: str | None = None,
) -> type:
    """A structured config for ``_target_: path``: ``name`` and every keyword parameter of ``target``.

    ``runtime`` parameters (supplied by the code, e.g. ``num_classes``) are left out; ``extra`` adds
    ``(name, annotation, default)`` fields that are not constructor parameters (e.g. ``ensemble_size``).
    Parameter defaults are the constructor's own: the signature is the schema. With ``module`` and
    ``qualname`` the schema is published there (:func:`publish`) so that pickled configs find it.
    """
    hints = typing.get_type_hints(target.__init__) if inspect.isclass(target) else typing.get_type_hints(target)
    fields: list[tuple[str, Any, dataclasses.Field]] = [
        ("_target_", str, dataclasses.field(default=path)),
        ("name", str, dataclasses.field(default=MISSING)),
    ]
    for name, p in inspect.signature(target).parameters.items():
        if name in runtime or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        fields.append((name, _omegaconf_type(hints.get(name, Any)), _field(p.default)))
    for name, hint, default in extra:
        fields.append((name, _omegaconf_type(hint), _field(default)))
    mirror = dataclasses.make_dataclass(f"{getattr(target, '__name__', 'target')}Config", fields, kw_only=True)
    mirror.__doc__ = f"Parameters of {path} (its constructor's signature)."
    if module and qualname:
        publish(mirror, module, qualname)
    return mirror


# --------------------------------------------------------------------------- validation and building
def to_plain(node: Any) -> Any:
    """OmegaConf containers -> plain dicts/lists (resolving interpolations); other values unchanged."""
    if isinstance(node, (DictConfig, ListConfig)):
        return OmegaConf.to_container(node, resolve=True)
    return node


def _lookup(data: Any, path: str) -> Any:
    node = data
    for part in path.replace("[", ".").replace("]", "").split("."):
        if not part:
            continue
        try:
            node = node[int(part)] if isinstance(node, list) else node[part]
        except (KeyError, IndexError, TypeError, ValueError):
            return None
    return node


def check_keys(mirror: type, data: Any, key: str) -> None:
    """Refuse keys the schema does not know (Hydra's ``+key=value`` bypasses struct mode)."""
    if not isinstance(data, Mapping):
        return
    fields = {f.name: f for f in dataclasses.fields(mirror)}
    for name, value in data.items():
        if name not in fields:
            known = ", ".join(sorted(fields))
            raise ConfigError(join(key, str(name)), value, f"one of the known keys of '{key or 'the config'}': {known}")
        hint = typing.get_type_hints(mirror)[name]
        nested = [a for a in (hint, *get_args(hint)) if dataclasses.is_dataclass(a)]
        if nested and isinstance(value, Mapping):
            check_keys(nested[0], value, join(key, name))


def validate(mirror: type, data: Any, key: str) -> dict[str, Any]:
    """``data`` merged onto the schema ``mirror``: plain dict with defaults filled in, types checked."""
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(key, data, f"a mapping with keys {[f.name for f in dataclasses.fields(mirror)]}")
    check_keys(mirror, data, key)
    try:
        merged = OmegaConf.merge(OmegaConf.structured(mirror), data)
        plain = OmegaConf.to_container(merged, resolve=True, throw_on_missing=True)
    except OmegaConfBaseException as exc:
        raise omegaconf_error(exc, data, key) from None
    assert isinstance(plain, dict)
    return plain


_OMEGACONF_TYPES = {"Integer": "an integer", "Float": "a number", "Boolean": "true or false", "String": "a string"}


def expected_type(message: str) -> str:
    """OmegaConf's "Value 'x' of type 'str' could not be converted to Float" as "a number"."""
    for omegaconf_name, expected in _OMEGACONF_TYPES.items():
        if message.endswith(f"could not be converted to {omegaconf_name}"):
            return expected
    if "is not a ListConfig, list or tuple" in message:
        return "a list [...] (a single value was given)"
    return message


def omegaconf_error(exc: OmegaConfBaseException, data: Any, key: str) -> ConfigError:
    """An OmegaConf validation error as a :class:`ConfigError` with the full key."""
    full = str(getattr(exc, "full_key", "") or "")
    message = str(getattr(exc, "msg", None) or exc).splitlines()[0]
    if "Missing mandatory value" in message:
        return ConfigError(join(key, full), None, "a value (the key is missing)")
    message = expected_type(message)
    if " is not a subclass of " in message or "Invalid type assigned" in message:
        message = f"a mapping ({message})"
    return ConfigError(join(key, full) if full else key, _lookup(data, full) if full else data, message)


def build(cls: type[T], data: Any, key: str) -> T:
    """Dataclass ``cls`` from ``data`` (a node or mapping) at config key ``key``, fully validated."""
    plain = validate(schema_of(cls), to_plain(data), key)
    return _construct(cls, plain, key)


def _construct(cls: type[T], data: Mapping[str, Any], key: str) -> T:
    hints = typing.get_type_hints(cls)
    kwargs = {
        f.name: _convert(data[f.name], hints[f.name], join(key, f.name))
        for f in dataclasses.fields(cls)
        if f.init and f.name in data
    }
    obj = cls.__new__(cls)
    object.__setattr__(obj, PREFIX_ATTR, key)  # check() in __post_init__ reports the full key
    try:
        obj.__init__(**kwargs)  # type: ignore[misc]
    except (TypeError, ValueError) as exc:
        raise ConfigError(key, dict(data), f"valid values for {cls.__name__} ({exc})") from None
    return obj


def _convert(value: Any, hint: Any, key: str) -> Any:
    """What OmegaConf cannot check: literals, fixed-length tuples, nested dataclasses, unions of them."""
    origin, args = get_origin(hint), get_args(hint)
    if value is None:
        return None
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        return _construct(hint, value, key)
    if origin is Literal:
        if value not in args:
            raise ConfigError(key, value, f"one of {list(args)}")
        return value
    if origin in (typing.Union, types.UnionType):
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1:
            return _convert(value, rest[0], key)
        for arg in rest:  # the first alternative that fits
            if _fits(value, arg):
                return _convert(value, arg, key)
        raise ConfigError(key, value, " or ".join(_describe(a) for a in rest))
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(key, value, _describe(hint))
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], join(key, i)) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(key, value, f"{len(args)} values ({_describe(hint)})")
        return tuple(_convert(v, a, join(key, i)) for i, (v, a) in enumerate(zip(value, args, strict=True)))
    if origin is list and args and isinstance(value, list):
        return [_convert(v, args[0], join(key, i)) for i, v in enumerate(value)]
    if origin is dict and len(args) == 2 and isinstance(value, Mapping):
        return {k: _convert(v, args[1], join(key, str(k))) for k, v in value.items()}
    return value


def _fits(value: Any, hint: Any) -> bool:
    origin = get_origin(hint)
    if hint in _SCALARS:
        return isinstance(value, hint) or (hint is float and isinstance(value, int) and not isinstance(value, bool))
    if origin in (list, tuple):
        return isinstance(value, (list, tuple))
    if dataclasses.is_dataclass(hint):
        return isinstance(value, Mapping)
    return True


def _describe(hint: Any) -> str:
    origin, args = get_origin(hint), get_args(hint)
    if origin is Literal:
        return f"one of {list(args)}"
    if origin is tuple:
        inner = ", ".join(_describe(a) for a in args if a is not Ellipsis)
        return f"a list [{inner}{', ...' if Ellipsis in args else ''}]"
    if origin is list:
        return f"a list of {_describe(args[0])}" if args else "a list"
    return {int: "an integer", float: "a number", str: "a string", bool: "true or false"}.get(
        hint, getattr(hint, "__name__", str(hint))
    )
