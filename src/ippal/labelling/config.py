"""The ``labelling`` config section."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from ippal.config.schema import check
from ippal.labelling.pseudo import PseudoLabelConfig


@dataclass(frozen=True)
class LabellingConfig:
    mode: Literal["oracle", "human"] = "oracle"
    """oracle: labels from the world's ground truth at the imaged poses; human: a person labels the
    exported images (see docs/labelling.md)."""
    folder: str = "labelling"
    """Human mode: where images are exported and label PNGs are expected (relative to the project)."""
    label_format: Literal["colour", "index"] = "colour"
    """Human mode with ``tool: png``: label PNGs colour-coded with the dataset's class colours
    (black = ignore), or grey index images (class index, 255 = ignore)."""
    tool: Literal["png", "labelstudio"] = "png"
    """Human mode: label PNG files in a folder (png), or a Label Studio project: tasks exported for
    import, Label Studio's JSON export read back (labelstudio; docs/labelling.md#label-studio)."""
    pseudo_labels: PseudoLabelConfig = field(default_factory=PseudoLabelConfig)
    """Pseudo labels from the mission's terrain map for pixels no human labelled (``ippal.labelling.pseudo``)."""

    def __post_init__(self) -> None:
        check(bool(self.folder), self, "folder", "a folder path")
