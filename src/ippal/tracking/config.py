"""The ``tracking`` config section."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ippal.config.schema import check


@dataclass(frozen=True)
class TrackingConfig:
    enabled: bool = True
    uri: str | None = None
    """MLflow tracking URI; null means ``sqlite:///<project root>/mlflow.db``. Point it at an
    ``mlflow server`` (http://...) for parallel sweeps."""
    experiment: str = "ippal"
    """MLflow experiment (one per study)."""
    log_models: bool = True
    """Upload checkpoints as run artifacts (they are DVC outputs as well)."""

    def __post_init__(self) -> None:
        check(bool(self.experiment), self, "experiment", "a non-empty MLflow experiment name")

    def resolved_uri(self, root: Path) -> str:
        if self.uri:
            return self.uri
        return f"sqlite:///{(root / 'mlflow.db').resolve()}"
