"""DVC stage ``label@i`` (one per iteration, from the foreach over ``iterations`` in params.yaml)."""

from ippal.pipeline import label
from ippal.pipeline.cli import run_stage

if __name__ == "__main__":
    run_stage(label.run, "label", with_iteration=True)
