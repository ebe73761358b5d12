"""The label cost of a labelled set, as ``retrain@i`` keeps it in the checkpoint and ``evaluate`` reports it.

The label stage writes the cost of the cumulative labelled set into ``ImageSet.meta["cost"]``::

    {"images": int, "human_pixels": int, "clicks": int | null, "pseudo_pixels": int, "pseudo_correct": int | null}

``human_pixels``: pixels a person (or the oracle) labelled; ``clicks``: their clicks (null for dense
labels); ``pseudo_pixels``: pixels labelled from the terrain map (never human cost); ``pseudo_correct``:
how many of those agree with the oracle (null where unknown). ``retrain@i`` copies it into
``checkpoint.meta["label_cost"]`` (None for a set written before costs were recorded), so ``evaluate``
reads it from the models it already depends on. A value that is absent stays None (not recorded): it
is never guessed.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ippal.core.errors import DataError

COST_KEYS = ("images", "human_pixels", "clicks", "pseudo_pixels", "pseudo_correct")
"""The keys of a label cost (each an integer >= 0, or null where not recorded)."""

ROW_KEYS = ("labelled_pixels", "clicks", "pseudo_pixels", "pseudo_accuracy")
"""The label-cost fields of an evaluation row."""


def checked_cost(cost: Any, source: str | Path) -> dict[str, int | None] | None:
    """``cost`` (a labelled set's ``meta["cost"]``) with every key of :data:`COST_KEYS`; None stays None.

    Keys it lacks become None (not recorded).

    Raises:
        DataError: naming ``source`` and the key: ``cost`` is not a mapping, a value is not an integer
            >= 0 (or null), or ``pseudo_correct`` exceeds ``pseudo_pixels``.
    """
    if cost is None:
        return None
    if not isinstance(cost, Mapping):
        raise DataError(source, f"label cost must be a mapping with {list(COST_KEYS)}, got {cost!r}")
    out: dict[str, int | None] = {}
    for key in COST_KEYS:
        value = cost.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 0):
            raise DataError(source, f"label cost {key!r} must be an integer >= 0 or null, got {value!r}")
        out[key] = value
    correct, pseudo = out["pseudo_correct"], out["pseudo_pixels"]
    if correct is not None and pseudo is not None and correct > pseudo:
        raise DataError(
            source, f"label cost 'pseudo_correct' ({correct}) exceeds 'pseudo_pixels' ({pseudo}): at most all correct"
        )
    return out


def row_fields(cost: Mapping[str, int | None] | None, pretrained: bool = False) -> dict[str, float | int | None]:
    """The evaluation row's cost fields (:data:`ROW_KEYS`) of a model trained on a set of cost ``cost``.

    ``labelled_pixels``: human pixels; ``clicks``; ``pseudo_pixels``; ``pseudo_accuracy``:
    ``pseudo_correct / pseudo_pixels`` (None where either is unknown or there is no pseudo pixel). The
    pre-trained network (``pretrained``) used no collected label: 0 pixels, 0 clicks, accuracy None. A
    ``cost`` of None (not recorded) gives None everywhere.
    """
    if pretrained:
        return {"labelled_pixels": 0, "clicks": 0, "pseudo_pixels": 0, "pseudo_accuracy": None}
    if cost is None:
        return dict.fromkeys(ROW_KEYS)
    pseudo, correct = cost.get("pseudo_pixels"), cost.get("pseudo_correct")
    accuracy = correct / pseudo if pseudo and correct is not None else None
    return {
        "labelled_pixels": cost.get("human_pixels"),
        "clicks": cost.get("clicks"),
        "pseudo_pixels": pseudo,
        "pseudo_accuracy": accuracy,
    }
