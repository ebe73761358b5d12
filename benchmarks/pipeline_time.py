"""Seconds per stage of the whole default experiment (``dvc repro``) and of one sweep job.

``--repro``: clones the project's committed HEAD into a scratch folder, composes ``params.yaml`` with the
given overrides (none: the committed composition), runs ``dvc repro`` there and reads each stage's
``<stage>: done in X s`` line. The difference between the wall clock and the stages' sum is DVC's own
work (hashing, the lock file, caching outputs) plus one Python start with its imports per stage.

``--sweep-job``: in the same kind of clone, runs ``python -m ippal.sweep`` twice with two seeds: the
first job computes the shared ``tile_dataset`` and ``pretrain``, the second reuses them, which is what
every further job of a study costs; its seconds per step come from the job's ``job.json``.

Both print Markdown tables (recorded in docs/benchmarks.md) and the final test mIoU. Run it on an idle
machine: it measures wall-clock time.

Usage: python benchmarks/pipeline_time.py [--repro] [--sweep-job] [--overrides key=value ...] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DONE = re.compile(r"^(?:\[[^\]]*\]\s*)?(?P<stage>[a-z_]+): done in (?P<seconds>[0-9.]+) s", re.MULTILINE)


def environment() -> dict[str, str]:
    """The current interpreter's tools first on PATH; the clone's src/ imported; no bars, no telemetry."""
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.update(IPPAL_PROGRESS="0", MLFLOW_DISABLE_TELEMETRY="true", DO_NOT_TRACK="true", DVC_NO_ANALYTICS="1")
    return env


def clone(into: Path) -> Path:
    """A clone of the project's HEAD (what a user checks out) at ``into/project``."""
    target = into / "project"
    subprocess.run(["git", "clone", "--quiet", str(ROOT), str(target)], check=True)
    return target


def run(cmd: list[str], cwd: Path, env: dict[str, str]) -> tuple[float, float, str]:
    """(wall s, CPU s of the children, stderr + stdout) of ``cmd``; stops on failure with its output."""
    cpu_before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    done = subprocess.run(cmd, cwd=cwd, env={**env, "PYTHONPATH": str(cwd / "src")}, capture_output=True, text=True)
    wall = time.perf_counter() - started
    cpu_after = resource.getrusage(resource.RUSAGE_CHILDREN)
    output = done.stderr + done.stdout
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({done.returncode}):\n{output[-4000:]}")
    cpu = (cpu_after.ru_utime - cpu_before.ru_utime) + (cpu_after.ru_stime - cpu_before.ru_stime)
    return wall, cpu, output


def final_miou(project: Path) -> float | None:
    path = project / "metrics" / "summary.json"
    if not path.exists():
        return None
    return float(json.loads(path.read_text())["final"]["miou"])


def repro(workdir: Path, overrides: list[str], env: dict[str, str]) -> None:
    project = clone(workdir)
    if overrides:
        run([sys.executable, "-m", "ippal.cli", "compose", *overrides], project, env)
    wall, cpu, output = run(["dvc", "repro"], project, env)
    per_stage: dict[str, list[float]] = defaultdict(list)
    for match in DONE.finditer(output):
        per_stage[match["stage"]].append(float(match["seconds"]))
    print(f"`dvc repro` in a clone of HEAD, overrides: {' '.join(overrides) or '(none)'}\n")
    print("| stage | runs | seconds |")
    print("|---|---|---|")
    for stage, values in per_stage.items():
        print(f"| `{stage}` | {len(values)} | {sum(values):.1f} |")
    stages = sum(sum(v) for v in per_stage.values())
    print(f"| stages | {sum(len(v) for v in per_stage.values())} | {stages:.1f} |")
    print(f"| DVC + process starts (wall - stages) | | {wall - stages:.1f} |")
    print(f"| **wall clock of `dvc repro`** | | **{wall:.1f}** ({wall / 60:.1f} min; {cpu:.0f} s CPU) |")
    print(f"\nfinal test mIoU: {final_miou(project)}\n")


def sweep_job(workdir: Path, overrides: list[str], env: dict[str, str]) -> None:
    project = clone(workdir)
    base = [sys.executable, "-m", "ippal.sweep", "sweep.name=bench", *overrides]
    first_wall, _, _ = run([*base, "seed=100"], project, env)
    wall, cpu, _ = run([*base, "seed=101"], project, env)
    jobs = sorted((project / "sweeps" / "bench").glob("*-s101"))
    if not jobs:
        sys.exit("the second sweep job left no folder under sweeps/bench")
    record = json.loads((jobs[-1] / "job.json").read_text())
    per_kind: dict[str, float] = defaultdict(float)
    counts: dict[str, int] = defaultdict(int)
    for step, seconds in record["seconds"].items():
        kind = step.split("@")[0]
        per_kind[kind] += seconds
        counts[kind] += 1
    print(f"sweep job with shared tile_dataset/pretrain, overrides: {' '.join(overrides) or '(none)'}\n")
    print("| step | runs | seconds |")
    print("|---|---|---|")
    for kind, seconds in per_kind.items():
        print(f"| `{kind}` | {counts[kind]} | {seconds:.1f} |")
    steps = sum(per_kind.values())
    print(f"| steps | {sum(counts.values())} | {steps:.1f} |")
    print(f"| **wall clock of the job's process** | | **{wall:.1f}** ({cpu:.0f} s CPU) |")
    print(f"\nfirst job (computing the shared stages): {first_wall:.1f} s wall\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repro", action="store_true", help="time `dvc repro` of the experiment")
    parser.add_argument("--sweep-job", action="store_true", help="time one sweep job with shared pre-training")
    parser.add_argument("--overrides", nargs="*", default=[], help="Hydra overrides, e.g. compute=fp32")
    parser.add_argument("--keep", type=Path, help="work in this folder and keep it (default: a removed temp dir)")
    args = parser.parse_args()
    if not (args.repro or args.sweep_job):
        parser.error("choose --repro and/or --sweep-job")
    env = environment()
    workdir = args.keep or Path(tempfile.mkdtemp(prefix="ippal-bench-"))
    workdir.mkdir(parents=True, exist_ok=True)
    try:
        if args.repro:
            repro(workdir / "repro", args.overrides, env)
        if args.sweep_job:
            sweep_job(workdir / "sweep", args.overrides, env)
    finally:
        if args.keep is None:
            shutil.rmtree(workdir, ignore_errors=True)


if __name__ == "__main__":
    main()
