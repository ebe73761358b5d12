"""Where every artefact of an experiment lives, relative to the project (or job) root.

``dvc.yaml`` declares the same paths; ``tests/test_dvc_yaml.py`` checks that the two agree.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ippal.config.iterations import labelled_name, mission_name, model_name


@dataclass(frozen=True)
class Layout:
    root: Path

    @property
    def data(self) -> Path:
        return self.root / "data"

    @property
    def world(self) -> Path:
        return self.data / "world"

    @property
    def sets(self) -> Path:
        return self.data / "sets"

    def set(self, name: str) -> Path:
        return self.sets / name

    @property
    def pictures(self) -> Path:
        return self.data / "pictures"

    @property
    def labelled_root(self) -> Path:
        return self.data / "labelled"

    def labelled(self, index: int) -> Path:
        """Cumulative labelled set after mission ``index`` (``-1``: the initial, empty one)."""
        return self.labelled_root / labelled_name(index)

    @property
    def models(self) -> Path:
        return self.data / "models"

    def model(self, index: int) -> Path:
        return self.models / model_name(index)

    @property
    def missions(self) -> Path:
        return self.data / "missions"

    def mission(self, index: int) -> Path:
        return self.missions / mission_name(index)

    def mission_pictures(self, index: int) -> Path:
        return self.pictures / mission_name(index)

    @property
    def tracking(self) -> Path:
        """Records of what reached MLflow (``evaluate.json``); uncached DVC outputs, absent in a clone."""
        return self.data / "tracking"

    @property
    def metrics(self) -> Path:
        return self.root / "metrics"

    @property
    def plots(self) -> Path:
        return self.root / "plots"
