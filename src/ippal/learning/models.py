"""Building networks from the ``model`` config section, and checkpoints that know what they hold.

A checkpoint (``model.pt``) stores the architecture (``_target_`` and its arguments), the class names,
one state dict per ensemble member and free-form metadata. Loading it into a different configuration
raises an error naming both sides instead of a shape mismatch deep inside torch.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import nn

from ippal.config.structured import to_plain
from ippal.config.targets import check_kwargs, resolve_target, split_kwargs
from ippal.core.atomic import atomic_write_bytes
from ippal.core.errors import ConfigError, DataError, IppalError
from ippal.core.seeding import derive_seed

FORMAT = "ippal-model/1"
MODEL_RESERVED = ("ensemble_size",)


@dataclass(frozen=True)
class NetworkSpec:
    """What a network is: class path and constructor arguments (without the number of classes)."""

    target: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    ensemble_size: int = 1

    @classmethod
    def from_config(cls, node: Any, key: str = "model") -> NetworkSpec:
        data = to_plain(node)
        if not isinstance(data, Mapping) or "_target_" not in data:
            raise ConfigError(f"{key}._target_", None, "a network class path (see conf/model/)")
        size = data.get("ensemble_size", 1)
        if not isinstance(size, int) or size < 1:
            raise ConfigError(f"{key}.ensemble_size", size, "an integer >= 1")
        target = resolve_target(data["_target_"], key, "model", nn.Module)
        kwargs = split_kwargs(data, MODEL_RESERVED)
        check_kwargs(target, kwargs, key, runtime=("num_classes",))
        return cls(str(data["_target_"]), dict(kwargs), int(size))

    def describe(self) -> str:
        args = ", ".join(f"{k}={v}" for k, v in sorted(self.kwargs.items()))
        return f"{self.target.rsplit('.', 1)[-1]}({args})"

    def build(self, num_classes: int) -> nn.Module:
        target = resolve_target(self.target, "model", "model", nn.Module)
        return target(num_classes=num_classes, **self.kwargs)

    def to_dict(self) -> dict[str, Any]:
        return {"_target_": self.target, **self.kwargs, "ensemble_size": self.ensemble_size}


@dataclass
class Checkpoint:
    """Ensemble members (one for a single network) of one architecture and class set."""

    spec: NetworkSpec
    classes: tuple[str, ...]
    members: list[nn.Module]
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def num_classes(self) -> int:
        return len(self.classes)

    def save(self, path: str | os.PathLike[str]) -> None:
        payload = {
            "format": FORMAT,
            "model": self.spec.to_dict(),
            "classes": list(self.classes),
            "members": [{k: v.detach().cpu() for k, v in m.state_dict().items()} for m in self.members],
            "meta": self.meta,
        }
        buffer = io.BytesIO()
        torch.save(payload, buffer)
        atomic_write_bytes(path, buffer.getvalue())

    def eval(self) -> Checkpoint:
        for m in self.members:
            m.eval()
        return self


def new_checkpoint(spec: NetworkSpec, classes: Sequence[str], seed: int) -> Checkpoint:
    """Freshly initialised members, member ``k`` seeded with ``derive_seed(seed, "init", k)``."""
    members = []
    for k in range(spec.ensemble_size):
        torch.manual_seed(derive_seed(seed, "init", k))
        members.append(spec.build(len(classes)))
    return Checkpoint(spec, tuple(classes), members)


def load_checkpoint(
    path: str | os.PathLike[str], expected: NetworkSpec | None = None, classes: Sequence[str] | None = None
) -> Checkpoint:
    """Load ``model.pt``; check it against the configured architecture and class set.

    Raises:
        DataError: unreadable file or a file that is not an ippal checkpoint.
        IppalError: architecture, ensemble size or classes differ from what the config expects.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "checkpoint not found (run the stage that trains it first)")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise DataError(path, f"not a readable checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise DataError(path, f"not an ippal checkpoint (expected format {FORMAT})")
    stored = payload["model"]
    spec = NetworkSpec(
        stored["_target_"],
        {k: v for k, v in stored.items() if k not in ("_target_", *MODEL_RESERVED)},
        int(stored.get("ensemble_size", 1)),
    )
    if expected is not None and (spec.target, spec.kwargs) != (expected.target, expected.kwargs):
        raise IppalError(
            f"checkpoint {path} holds {spec.describe()} but the model config asks for "
            f"{expected.describe()}; re-run the stage that trains it (or fix conf/model/)"
        )
    if expected is not None and spec.ensemble_size != expected.ensemble_size:
        raise IppalError(
            f"checkpoint {path} holds an ensemble of {spec.ensemble_size} but model.ensemble_size is "
            f"{expected.ensemble_size}; re-run the stage that trains it"
        )
    stored_classes = tuple(payload["classes"])
    if classes is not None and tuple(classes) != stored_classes:
        raise IppalError(
            f"checkpoint {path} predicts {len(stored_classes)} classes {list(stored_classes)} but the "
            f"dataset has {len(classes)} classes {list(classes)}"
        )
    members = []
    for state in payload["members"]:
        net = spec.build(len(stored_classes))
        try:
            net.load_state_dict(state)
        except RuntimeError as exc:
            raise IppalError(f"checkpoint {path} does not fit {spec.describe()}: {str(exc).splitlines()[0]}") from None
        members.append(net.eval())
    return Checkpoint(spec, stored_classes, members, dict(payload.get("meta", {})))
