"""DVC stage ``tile_dataset``: the flight world, pre-training/validation/test sets and pictures."""

from ippal.pipeline import tile_dataset
from ippal.pipeline.cli import run_stage

if __name__ == "__main__":
    run_stage(tile_dataset.run, "tile_dataset")
