"""Entry-point helper for the stage scripts: load params, run a step, report errors without tracebacks.

Output goes through :mod:`logging` (configured here by :func:`ippal.core.logs.configure_logging`):
the step's summary and ``<stage>: done in X s`` at INFO, an error as one ``error: ...`` line.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

from omegaconf import DictConfig

from ippal.core.errors import IppalError
from ippal.core.logs import configure_logging
from ippal.pipeline.guard import ParamsSnapshot, clean_stage_temporaries

logger = logging.getLogger(__name__)
Step = Callable[..., object]


def quiet_third_party() -> None:
    """Environment defaults every stage wants: no telemetry, no analytics."""
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
    os.environ.setdefault("DO_NOT_TRACK", "true")
    os.environ.setdefault("DVC_NO_ANALYTICS", "1")


def run_stage(step: Step, description: str, with_iteration: bool = False) -> None:
    """Parse ``--params`` (and ``--iteration``), run ``step(params, root[, iteration])``.

    A :class:`~ippal.core.errors.IppalError` ends the process with its message and exit code 2,
    Ctrl-C with exit code 130. Before the step, temporaries an interrupted run left next to the stage's
    outputs are removed; after it, the stage fails if ``--params`` changed while it ran
    (:mod:`ippal.pipeline.guard`).
    """
    quiet_third_party()
    configure_logging()
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--params", default="params.yaml", help="composed experiment config")
    parser.add_argument("--root", default=".", help="project (or job) root holding data/")
    if with_iteration:
        parser.add_argument("--iteration", type=int, required=True, help="0-based mission index")
    args = parser.parse_args()
    from ippal.config.params import load_params

    started = time.perf_counter()
    iteration = args.iteration if with_iteration else None
    try:
        snapshot = ParamsSnapshot.take(args.params)
        params: DictConfig = load_params(args.params)
        root = Path(args.root).resolve()
        clean_stage_temporaries(root, description, iteration)
        if with_iteration:
            step(params, root, args.iteration)
        else:
            step(params, root)
        snapshot.check(description if iteration is None else f"{description}@{iteration}")
    except IppalError as exc:
        logger.error("%s", exc)
        sys.exit(2)
    except KeyboardInterrupt:
        logger.error("interrupted: nothing was written; run the stage again to redo it")
        sys.exit(130)
    logger.info("%s: done in %.1f s", description, time.perf_counter() - started)
