"""DVC stage ``evaluate``: every iteration's model on the test set; the active-learning curve."""

from ippal.pipeline import evaluate
from ippal.pipeline.cli import run_stage

if __name__ == "__main__":
    run_stage(evaluate.run, "evaluate")
