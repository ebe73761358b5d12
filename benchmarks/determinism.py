"""Does the same config give the same files, run after run, in-process and as stage processes?

Runs the experiment chain ``--runs`` times into fresh folders under ``--out`` and, after every step,
hashes (SHA-256) the files the step wrote under ``data/`` and ``metrics/`` (``data/tracking`` and the
pictures aside: they hold times and MLflow ids). Run k runs its steps in this process (``inprocess``), as
the stage scripts in a process each, the way DVC runs them (``subprocess``), or alternating (``both``:
even runs in-process, odd ones as processes); ``--threads 2 1`` gives run k the k-th thread count of the
list, cyclically (``OMP_NUM_THREADS``, which every step applies to torch); ``--tracking processes`` logs
the runs made of processes to MLflow, as the integration test's DVC run does. Prints a Markdown table,
one row per step: ``=`` where a run wrote the same bytes as run 0, else how many files differ and the
first. The first row with a difference is the step to look at; the steps after it differ by consequence.
Exit status 1 if any run differs.

Usage: python benchmarks/determinism.py [--runs 3] [--mode both] [--threads N ...] [--tracking off|on|processes]
       [--out DIR] [override ...]
Default overrides: the tiny chain of the integration tests (two missions, about a minute per run).
Results: docs/benchmarks.md (determinism).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from omegaconf import DictConfig

from ippal.config.compose import compose, to_yaml
from ippal.pipeline.chain import steps

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tests.conftest import TINY_DATASET, TINY_TRAINING  # noqa: E402  the integration tests' tiny chain

TINY_CHAIN = [*TINY_DATASET, *TINY_TRAINING, "num_missions=2", "mission.budget_s=120", "tracking.enabled=false"]
SKIPPED = ("data/tracking/", "data/pictures/")


def tree_hashes(root: Path) -> dict[str, str]:
    """SHA-256 of every file under ``root/data`` and ``root/metrics`` (but :data:`SKIPPED`), by relative path."""
    out = {}
    for top in ("data", "metrics"):
        for path in sorted((root / top).rglob("*")):
            rel = path.relative_to(root).as_posix()
            if path.is_file() and not rel.startswith(SKIPPED):
                out[rel] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def run_step_process(stage: str, params_file: Path, root: Path) -> None:
    """One step as DVC runs it: ``python stages/<name>.py --params ... --root ... [--iteration i]``."""
    name, _, iteration = stage.partition("@")
    command = [sys.executable, str(ROOT / "stages" / f"{name}.py"), "--params", str(params_file), "--root", str(root)]
    if iteration:
        command += ["--iteration", iteration]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "IPPAL_PROGRESS": "0"}
    subprocess.run(command, check=True, env=env, cwd=root, stdout=subprocess.DEVNULL)


def run_once(params: DictConfig, root: Path, as_processes: bool) -> dict[str, dict[str, str]]:
    """Run the chain in ``root``; per step, the hashes of the files it wrote or changed."""
    root.mkdir(parents=True)
    params_file = root / "params.yaml"
    params_file.write_text(to_yaml(params))
    written: dict[str, dict[str, str]] = {}
    before: dict[str, str] = {}
    for step in steps(params):
        if as_processes:
            run_step_process(step.stage, params_file, root)
        else:
            step.run(params, root)
        after = tree_hashes(root)
        written[step.stage] = {k: v for k, v in after.items() if before.get(k) != v}
        before = after
    return written


def differences(reference: dict[str, str], other: dict[str, str]) -> list[str]:
    """Paths written by one run of a step but not the other, or with other bytes."""
    return sorted(k for k in reference.keys() | other.keys() if reference.get(k) != other.get(k))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--mode", choices=("inprocess", "subprocess", "both"), default="both")
    parser.add_argument("--threads", type=int, nargs="+", default=None, help="OMP_NUM_THREADS per run, cyclic")
    parser.add_argument(
        "--tracking",
        choices=("off", "on", "processes"),
        default="off",
        help="MLflow (SQLite in the run's folder) in no run, every run, or the runs made of processes",
    )
    parser.add_argument("--out", type=Path, default=None, help="folder for the runs (default: a temporary one)")
    parser.add_argument("overrides", nargs="*", default=None)
    args = parser.parse_args()
    overrides = args.overrides if args.overrides else TINY_CHAIN
    out = args.out or Path(tempfile.mkdtemp(prefix="ippal-determinism-"))
    modes = [args.mode == "subprocess" or (args.mode == "both" and k % 2 == 1) for k in range(args.runs)]
    tracked = [args.tracking == "on" or (args.tracking == "processes" and p) for p in modes]
    threads = [None if args.threads is None else args.threads[k % len(args.threads)] for k in range(args.runs)]
    runs = []
    for k, as_processes in enumerate(modes):
        if threads[k] is not None:
            os.environ["OMP_NUM_THREADS"] = str(threads[k])
        tracking = [f"tracking.enabled={tracked[k]}"]
        if tracked[k]:
            tracking += [f"tracking.uri=sqlite:///{out / f'run{k}' / 'mlflow.db'}", "tracking.experiment=determinism"]
        params = compose([*overrides, *tracking], ROOT / "conf")
        runs.append(run_once(params, out / f"run{k}", as_processes))
    names = [
        f"run {k} ({'processes' if p else 'in-process'}{'' if t is None else f', {t} threads'}"
        f"{', MLflow' if m else ''})"
        for k, (p, t, m) in enumerate(zip(modes, threads, tracked, strict=True))
    ]
    header = ["step", *names[1:]]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    differ = False
    for stage in runs[0]:
        cells = []
        for run in runs[1:]:
            changed = differences(runs[0][stage], run.get(stage, {}))
            differ |= bool(changed)
            cells.append("=" if not changed else f"{len(changed)} files differ ({changed[0]})")
        print(f"| {stage} ({len(runs[0][stage])} files) | " + " | ".join(cells) + " |")
    print(f"\n{names[0]} is the reference; folders in {out}")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
