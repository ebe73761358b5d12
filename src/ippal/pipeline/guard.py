"""Guards around one run of a DVC stage, so that what DVC records in ``dvc.lock`` stays true.

* **Leftover temporaries.** A stage killed while writing leaves ``.<output>.tmp-*`` (or
  ``.<output>.old-*``) next to its outputs (:mod:`ippal.core.atomic`). ``.dvcignore`` keeps them out
  of DVC's hashes; :func:`clean_stage_temporaries` removes them when the stage runs again.
* **params.yaml changing under a stage.** DVC records the params a stage declares as they are in
  ``params.yaml`` when the stage *ends*. Composing another config while ``dvc repro`` runs would
  record values the results were not computed from (and ``dvc status`` would then say "up to
  date"). :class:`ParamsSnapshot` notices and fails the stage, and DVC records nothing for a stage
  that fails.
"""

from __future__ import annotations

import hashlib
import logging
from dataclasses import dataclass
from pathlib import Path

from ippal.core.atomic import clean_stale_temporaries
from ippal.core.errors import DataError
from ippal.pipeline.layout import Layout

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ParamsSnapshot:
    """The content (SHA-256) of the params file as a stage read it at its start."""

    path: Path
    digest: str | None

    @classmethod
    def take(cls, path: str | Path) -> ParamsSnapshot:
        return cls(Path(path), _digest(Path(path)))

    def check(self, stage: str) -> None:
        """Raise :class:`DataError` if the file's content is no longer what it was at :meth:`take`."""
        if _digest(self.path) != self.digest:
            raise DataError(
                self.path,
                f"changed while stage {stage} ran (`ippal compose` or an edit during `dvc repro`?), so its "
                "results do not match the params DVC would record for it; run `dvc repro` again",
            )


def _digest(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except FileNotFoundError:
        return None


STAGE_NAMES = ("tile_dataset", "pretrain", "mission", "label", "retrain", "evaluate")
"""The stages whose outputs :func:`stage_outputs` knows (dvc.yaml's, checked by tests/test_dvc_yaml.py)."""


def stage_outputs(layout: Layout, stage: str, iteration: int | None = None) -> list[Path]:
    """The outputs ``dvc.yaml`` declares for ``stage`` (``mission`` with ``iteration``: ``mission@i``).

    ``tests/test_dvc_yaml.py`` checks that these agree with dvc.yaml's ``outs``, ``metrics`` and ``plots``.
    """
    if stage in ("mission", "label", "retrain") and iteration is None:
        raise ValueError(f"stage {stage} needs an iteration")
    i = -1 if iteration is None else int(iteration)
    outputs = {
        "tile_dataset": lambda: [layout.world, layout.sets, layout.labelled(-1), layout.pictures / "tile_dataset"],
        "pretrain": lambda: [layout.model(0)],
        "mission": lambda: [layout.mission(i), layout.mission_pictures(i)],
        "label": lambda: [layout.labelled(i)],
        "retrain": lambda: [layout.model(i + 1)],
        "evaluate": lambda: [
            layout.metrics / "summary.json",
            layout.metrics / "evaluation.json",
            layout.plots / "active_learning.csv",
            layout.plots / "per_class_iou.csv",
            layout.plots / "active_learning.png",
            layout.plots / "per_class_iou.png",
            layout.tracking / "evaluate.json",
        ],
    }
    if stage not in outputs:
        raise ValueError(f"unknown stage {stage!r}: expected one of {', '.join(STAGE_NAMES)}")
    return outputs[stage]()


def clean_stage_temporaries(root: Path, stage: str, iteration: int | None = None) -> list[Path]:
    """Remove the temporaries of ``stage``'s outputs that an interrupted run left; returns them.

    Only ``.<output>.tmp-*`` / ``.<output>.old-*`` of this stage's own outputs are touched, never
    those of another stage writing into the same folder. A script that is not one of the pipeline's
    stages (a user's own step run through ``run_stage``) declares no outputs here: nothing is removed.
    """
    if stage not in STAGE_NAMES:
        return []
    by_parent: dict[Path, list[str]] = {}
    for output in stage_outputs(Layout(root), stage, iteration):
        by_parent.setdefault(output.parent, []).append(output.name)
    removed: list[Path] = []
    for parent, names in by_parent.items():
        removed.extend(clean_stale_temporaries(parent, names))
    for path in removed:
        log.info("removed %s, left by an interrupted run of %s", path, stage)
    return removed
