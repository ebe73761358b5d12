"""Statistics of study reports: means with Student-t intervals over seeds, and paired differences.

Seeds are the replicates: a value per seed, the sample standard deviation (``ddof=1``) and the 95 %
interval ``mean +- t_{0.975, n-1} * s / sqrt(n)``. A paired difference pairs two groups' values seed by
seed (same seed, the same world draw and initialisation of re-training), which removes the variation
the two groups share.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

LEVEL = 0.95
"""Coverage of the intervals."""


@dataclass(frozen=True)
class Interval:
    """A mean over ``n`` values with its 95 % t-interval ``[mean - half, mean + half]``.

    ``half`` is NaN for fewer than two values (no interval); ``std`` is the sample standard deviation
    (``ddof=1``, NaN for one value).
    """

    mean: float
    half: float
    std: float
    n: int

    def to_dict(self) -> dict[str, float | int]:
        return {
            "mean": self.mean,
            "ci95": [self.mean - self.half, self.mean + self.half],
            "half": self.half,
            "std": self.std,
            "n": self.n,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, float | int | None]) -> Interval:
        """The interval :meth:`to_dict` gave, as read back from JSON, where a NaN was written as null
        (:func:`ippal.core.jsonio.write_json`): one value's ``half`` and ``std`` come back NaN."""
        number = {k: math.nan if data[k] is None else float(data[k]) for k in ("mean", "half", "std")}
        return cls(n=int(data["n"] or 0), **number)

    def text(self, digits: int = 3) -> str:
        """``0.512 ± 0.021`` (the interval's half width), ``0.512`` for one value, ``n/a`` for none."""
        if self.n == 0 or not math.isfinite(self.mean):
            return "n/a"
        if not math.isfinite(self.half):
            return f"{self.mean:.{digits}f}"
        return f"{self.mean:.{digits}f} ± {self.half:.{digits}f}"


def t_interval(values: Sequence[float]) -> Interval:
    """Mean and 95 % Student-t interval of ``values`` (NaN values are left out)."""
    from scipy import stats

    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], float)
    n = len(x)
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    mean = float(x.mean())
    if n < 2:
        return Interval(mean, math.nan, math.nan, 1)
    std = float(x.std(ddof=1))
    half = float(stats.t.ppf(0.5 + LEVEL / 2, n - 1) * std / math.sqrt(n))
    return Interval(mean, half, std, n)


def paired_difference(values: Mapping[int, float], reference: Mapping[int, float]) -> Interval:
    """``values - reference`` seed by seed, over the seeds both have: mean, 95 % t-interval, n pairs."""
    seeds = sorted(set(values) & set(reference))
    return t_interval([values[s] - reference[s] for s in seeds])
