"""The ``tracking`` config section."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ippal.config.schema import check


@dataclass(frozen=True)
class TrackingConfig:
    enabled: bool = True
    uri: str | None = None
    """MLflow tracking URI; null means ``$MLFLOW_TRACKING_URI`` if set, else
    ``sqlite:///<project root>/mlflow.db``. Point it at an ``mlflow server`` (http://...) for clusters."""
    experiment: str = "ippal"
    """MLflow experiment (one per study)."""
    log_models: bool = True
    """Upload checkpoints as run artifacts (they are DVC outputs as well)."""

    def __post_init__(self) -> None:
        check(bool(self.experiment), self, "experiment", "a non-empty MLflow experiment name")

    def resolved_uri(self, root: Path) -> str:
        """``uri``, else ``$MLFLOW_TRACKING_URI``, else ``sqlite:///<root>/mlflow.db``.

        Queued DVC experiments run in temporary copies of the project: export an absolute
        ``MLFLOW_TRACKING_URI`` before ``dvc queue start`` so that they all write to one database.
        """
        if self.uri:
            return self.uri
        env = os.environ.get("MLFLOW_TRACKING_URI")
        if env:
            return env
        return f"sqlite:///{(root / 'mlflow.db').resolve()}"
