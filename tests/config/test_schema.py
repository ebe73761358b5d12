from dataclasses import dataclass, field
from typing import Literal

import pytest

from ippal.config.schema import check
from ippal.config.structured import build
from ippal.core.errors import ConfigError
from ippal.uav.camera import CameraConfig


@dataclass(frozen=True)
class Inner:
    k: int = 3


@dataclass(frozen=True)
class Outer:
    name: str
    size: tuple[int, int] = (1, 2)
    mode: Literal["a", "b"] = "a"
    rate: float = 0.5
    inner: Inner = field(default_factory=Inner)
    maybe: int | None = None

    def __post_init__(self):
        check(self.rate > 0, self, "rate", "a positive rate")


def test_builds_nested_sections():
    cfg = build(Outer, {"name": "x", "size": [3, 4], "inner": {"k": 7}, "rate": 2}, "top")
    assert cfg == Outer("x", (3, 4), "a", 2.0, Inner(7))


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({}, "'top.name' = None: expected a value \\(the key is missing\\)"),
        ({"name": "x", "size": [1]}, "'top.size' = \\[1\\]: expected 2 values"),
        ({"name": "x", "mode": "c"}, "'top.mode' = 'c': expected one of \\['a', 'b'\\]"),
        ({"name": "x", "rate": "fast"}, "'top.rate' = 'fast': expected a number"),
        ({"name": "x", "rate": -1}, "'top.rate' = -1.0: expected a positive rate"),
        ({"name": "x", "inner": {"k": 1.5}}, "'top.inner.k' = 1.5: expected an integer"),
        ({"name": "x", "typo": 1}, "'top.typo' = 1: expected one of the known keys"),
    ],
)
def test_errors_name_key_value_and_expectation(data, message):
    with pytest.raises(ConfigError, match=message):
        build(Outer, data, "top")


def test_camera_config_ranges():
    with pytest.raises(ConfigError, match="uav.camera.resolution_px.*multiple of 8"):
        build(CameraConfig, {"resolution_px": [60, 64]}, "uav.camera")
    with pytest.raises(ConfigError, match="uav.camera.out_of_bounds.*'clip', 'reject'"):
        build(CameraConfig, {"out_of_bounds": "wrap"}, "uav.camera")
