"""Names of the artefacts of each active-learning iteration, shared by ``dvc.yaml`` and the pipeline.

Iteration ``i`` (0-based) flies mission ``i`` with model ``i`` (model 0 is the pre-trained one), labels
its images into the cumulative labelled set ``i`` and re-trains model ``i + 1``.
"""

from __future__ import annotations

from ippal.core.errors import ConfigError

INITIAL_LABELLED = "initial"
"""The labelled set before the first mission (empty: no target-domain labels are available)."""


def model_name(index: int) -> str:
    return f"model_{index:02d}"


def mission_name(index: int) -> str:
    return f"mission_{index:02d}"


def labelled_name(index: int) -> str:
    """Cumulative labelled set after mission ``index``; ``-1`` is the initial (empty) set."""
    return INITIAL_LABELLED if index < 0 else f"labelled_{index:02d}"


def iteration_items(num_missions: int) -> list[dict[str, object]]:
    """One dict per iteration with the names DVC's ``foreach`` templates into each stage."""
    if int(num_missions) < 1:
        raise ConfigError("num_missions", num_missions, "at least 1 mission")
    return [
        {
            "i": i,
            "mission": mission_name(i),
            "model_in": model_name(i),
            "model_out": model_name(i + 1),
            "labelled_before": labelled_name(i - 1),
            "labelled_after": labelled_name(i),
        }
        for i in range(int(num_missions))
    ]
