"""Step ``label@i``: label the images of mission i and append them to the labelled set.

Output ``data/labelled/labelled_ii/``: every image labelled so far (missions 0..i), cumulative, so that
re-training i reads one folder.
"""

from __future__ import annotations

import logging
from pathlib import Path

from omegaconf import DictConfig

from ippal.config.iterations import mission_name
from ippal.config.params import typed_section
from ippal.core.imageset import ImageSet
from ippal.labelling import human, labelstudio
from ippal.labelling.config import LabellingConfig
from ippal.labelling.oracle import oracle_labels
from ippal.pipeline.layout import Layout
from ippal.tracking.runs import tracked_step
from ippal.uav.camera import Camera, CameraConfig
from ippal.world.world import World

logger = logging.getLogger(__name__)


def run(params: DictConfig, root: Path, iteration: int) -> dict:
    layout = Layout(root)
    cfg = typed_section(params, "labelling", LabellingConfig, required=False)
    collected = ImageSet.load(layout.mission(iteration) / "collected")
    earlier = ImageSet.load(layout.labelled(iteration - 1), require_labels=True)
    world = World.load(layout.world)
    if cfg.mode == "oracle":
        camera = Camera(typed_section(params, "uav.camera", CameraConfig))
        new = oracle_labels(collected, world, camera)
    else:
        folder = (root / cfg.folder / mission_name(iteration)).resolve()
        if cfg.tool == "labelstudio":
            labelstudio.export(collected, folder, world.classes)
            new = labelstudio.import_labels(collected, folder, world.classes)
        else:
            human.export(collected, folder, world.classes, cfg.label_format)
            new = human.import_labels(collected, folder, world.classes, cfg.label_format)
    cumulative = earlier.concatenate(new)
    cumulative.meta = {
        "name": f"labelled after mission {iteration}",
        "classes": world.classes.to_dict(),
        "missions": iteration + 1,
    }
    with tracked_step(params, root, f"label@{iteration}") as (_, run_handle):
        cumulative.save(layout.labelled(iteration))
        if run_handle is not None:
            run_handle.log_metrics({"new_images": len(new), "labelled_images": len(cumulative)}, step=iteration)
    logger.info(f"label {iteration}: {len(new)} new images ({cfg.mode}), {len(cumulative)} labelled in all")
    return {"new": len(new), "total": len(cumulative)}
