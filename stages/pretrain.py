"""DVC stage ``pretrain``: the pre-trained network every re-training starts from."""

from ippal.pipeline import pretrain
from ippal.pipeline.cli import run_stage

if __name__ == "__main__":
    run_stage(pretrain.run, "pretrain")
