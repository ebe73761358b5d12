"""Giving platforms (:mod:`ippal.config.platform`) to the records and job folders made before they were recorded.

``python -m ippal.pipeline.platforms show`` prints this machine's platform and its key.

``python -m ippal.pipeline.platforms legacy docs/studies`` gives every committed record that names no
platform :data:`ippal.config.platform.LEGACY` (the machine of the sessions before platforms were recorded),
after checking what that claim rests on: among those records, the jobs of one world and pre-training
(``dataset``, ``pretrain.enabled``, ``pretrain.seed``) have the same iteration-0 test metrics, so they start
from one pre-trained network; a group that disagrees is an error, and nothing is written.

``python -m ippal.pipeline.platforms here sweeps`` gives this machine's platform to the job folders
(``job.json`` of a job that ran, not a copy or a restore: theirs come from their source) and the shared
stages (``complete.json``) under a sweeps root that name none. Only on the machine that computed them:
it cannot be checked, so each one stamped says it was stamped afterwards (``platform_stamped``).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

from ippal.config.platform import LEGACY, fingerprint, here, label, raw_key
from ippal.core.errors import DataError, IppalError
from ippal.core.jsonio import read_json, write_json
from ippal.report.records import JOB_RECORD, PLATFORM_KEY

logger = logging.getLogger("ippal.pipeline.platforms")  # its name under `python -m` too (else __main__: unset level)

PRETRAIN_IDENTITY = ("dataset", "pretrain.enabled", "pretrain.seed")
"""The record factors that fix a job's pre-trained network (its iteration-0 model) in the study presets."""

ITERATION_ZERO = ("miou", "accuracy", "f1", "ece")
"""The iteration-0 test metrics two jobs of one pre-trained network share (to :data:`TOLERANCE`)."""

TOLERANCE = 1e-8
"""Absolute: the ECE of an ensemble job's iteration 0 (the same network, summed in another order) differs
in the tenth digit; two platforms' pre-trained networks differ in the second or third."""


def _pretrain_group(config: dict[str, Any]) -> tuple:
    return (*(config.get(k) for k in PRETRAIN_IDENTITY), config.get("evaluation.inference"))


def _same(a: tuple, b: tuple) -> bool:
    return all(
        x is None or y is None or math.isclose(x, y, rel_tol=0, abs_tol=TOLERANCE) for x, y in zip(a, b, strict=True)
    )


def stamp_legacy(root: Path) -> list[Path]:
    """Give the records under ``root/<study>/jobs/`` that name no platform :data:`LEGACY`; the files changed.

    Raises:
        DataError: two unstamped records of one pre-training differ at iteration 0 (both named): they were
            not made on one platform, and nothing is written.
    """
    pending: list[tuple[Path, dict[str, Any]]] = []
    first: dict[tuple, tuple[Path, tuple]] = {}
    groups: dict[tuple, int] = defaultdict(int)
    for path in sorted(Path(root).glob("*/jobs/*.json")):
        data = read_json(path)
        if data.get(PLATFORM_KEY) is not None:
            continue
        group = _pretrain_group(data["config"])
        start = tuple(data["iterations"][0].get(k) for k in ITERATION_ZERO)
        if group in first and not _same(first[group][1], start):
            other = first[group][0]
            raise DataError(
                path,
                f"iteration 0 gives {dict(zip(ITERATION_ZERO, start, strict=True))}, {other} (the same "
                f"pre-training {group}) {dict(zip(ITERATION_ZERO, first[group][1], strict=True))}: not one "
                "platform's records; nothing stamped",
            )
        first.setdefault(group, (path, start))
        groups[group] += 1
        pending.append((path, data))
    for path, data in pending:
        data[PLATFORM_KEY] = LEGACY
        write_json(path, data)
    for group, count in sorted(groups.items(), key=str):
        logger.info("pre-training %s: %d records, one iteration-0 result %s", group, count, first[group][1])
    logger.info("%s: %d records given the legacy platform %s", root, len(pending), label(LEGACY))
    return [path for path, _ in pending]


def stamp_here(sweeps_root: Path) -> list[Path]:
    """Give this machine's platform to the run jobs' ``job.json`` and the shared stages' ``complete.json``
    under ``sweeps_root`` that name none (see the module docstring); the files changed."""
    changed = []
    mine = {**fingerprint(), "platform_stamped": "after the run, on the machine that computed it"}
    for path in sorted(Path(sweeps_root).glob("*/*/" + JOB_RECORD)):
        data = read_json(path)
        if data.get(PLATFORM_KEY) is not None or data.get("restored_from") or data.get("reused_from"):
            continue
        data[PLATFORM_KEY] = mine
        write_json(path, data)
        changed.append(path)
    for path in sorted(Path(sweeps_root).glob("*/*/complete.json")):
        data = read_json(path)
        if data.get(PLATFORM_KEY) is None:
            data[PLATFORM_KEY] = mine
            write_json(path, data)
            changed.append(path)
    logger.info("%s: %d files given this machine's platform %s", sweeps_root, len(changed), label(mine))
    return changed


def main(argv: list[str] | None = None) -> int:
    from ippal.core.logs import configure_logging

    parser = argparse.ArgumentParser(prog="python -m ippal.pipeline.platforms", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("show", help="print this machine's platform (JSON) and its key")
    legacy = sub.add_parser("legacy", help="give the committed records that name no platform the legacy one")
    legacy.add_argument("root", type=Path, help="the studies folder, e.g. docs/studies")
    mine = sub.add_parser("here", help="give this machine's platform to job folders and shared stages naming none")
    mine.add_argument("sweeps_root", type=Path, help="the sweeps folder, e.g. sweeps")
    args = parser.parse_args(argv)
    configure_logging()
    try:
        if args.command == "show":
            mine = fingerprint()
            sys.stdout.write(json.dumps({"key": here(), "raw_key": raw_key(mine), **mine}, indent=2) + "\n")
        elif args.command == "legacy":
            stamp_legacy(args.root)
        else:
            stamp_here(args.sweeps_root)
    except IppalError as exc:
        logger.error("%s", exc)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
