"""DVC stage ``mission@i`` (one per iteration, from the foreach over ``iterations`` in params.yaml)."""

from ippal.pipeline import mission
from ippal.pipeline.cli import run_stage

if __name__ == "__main__":
    run_stage(mission.run, "mission", with_iteration=True)
