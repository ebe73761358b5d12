"""DVC stage ``retrain@i`` (one per iteration, from the foreach over ``iterations`` in params.yaml)."""

from ippal.pipeline import retrain
from ippal.pipeline.cli import run_stage

if __name__ == "__main__":
    run_stage(retrain.run, "retrain", with_iteration=True)
