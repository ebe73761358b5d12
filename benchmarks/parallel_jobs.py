"""Training throughput of one job with every core against several one-thread jobs side by side.

A study is many independent jobs, so what counts is images trained per second *in all*. This runs the
default network's training step (U-Net base 16 with dropout 0.5, 64 px, batch 8: forward, cross-entropy,
backward, AdamW, as in ``benchmarks/learning_speed.py``) for ``--seconds`` in fresh processes:

* ``1 x N threads``: one process with torch's intra-op threads set to the N cores;
* ``N x 1 thread``: N processes at once, each with one thread (what ``hydra/launcher=joblib
  hydra.launcher.n_jobs=N`` gives each job on an N-core machine).

``--repeat`` alternates the two. Prints a Markdown table (per repeat: images/s of the single process, of
each parallel process and their sum, and the ratio); results are recorded in docs/benchmarks.md
("Parallel study jobs"). Run it on an otherwise idle machine.

Usage: python benchmarks/parallel_jobs.py [--seconds 15] [--repeat 2] [--cores N]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time


def child(threads: int, seconds: float) -> None:
    """Train for ``seconds`` with ``threads`` threads; print images/s as JSON."""
    import torch
    import torch.nn.functional as F

    from ippal.learning.unet import UNet

    torch.set_num_threads(threads)
    torch.manual_seed(0)
    net = UNet(6, base=16, dropout=0.5)
    opt = torch.optim.AdamW(net.parameters(), 1e-3)
    x, y = torch.randn(8, 3, 64, 64), torch.randint(0, 6, (8, 64, 64))

    def step() -> None:
        opt.zero_grad()
        F.cross_entropy(net(x), y).backward()
        opt.step()

    for _ in range(5):  # warm-up
        step()
    start, steps = time.perf_counter(), 0
    while time.perf_counter() - start < seconds:
        step()
        steps += 1
    print(json.dumps({"threads": threads, "images_per_s": steps * 8 / (time.perf_counter() - start)}))


def run(processes: int, threads: int, seconds: float) -> list[float]:
    """Images/s of each of ``processes`` concurrent children with ``threads`` threads each."""
    env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
    command = [sys.executable, __file__, "--child", str(threads), "--seconds", str(seconds)]
    children = [subprocess.Popen(command, stdout=subprocess.PIPE, text=True, env=env) for _ in range(processes)]
    out = [c.communicate()[0] for c in children]
    if any(c.returncode for c in children):
        raise SystemExit("a child process failed")
    return [json.loads(o.strip().splitlines()[-1])["images_per_s"] for o in out]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=15.0)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--cores", type=int, default=len(os.sched_getaffinity(0)))
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        child(args.child, args.seconds)
        return
    n = args.cores
    print(f"U-Net base 16, 64 px, batch 8, training steps for {args.seconds:g} s; {n} cores\n")
    print(f"| repeat | 1 x {n} threads (images/s) | {n} x 1 thread (images/s each) | {n} x 1 thread, sum | ratio |")
    print("|---|---|---|---|---|")
    for k in range(args.repeat):
        single = run(1, n, args.seconds)[0]
        each = run(n, 1, args.seconds)
        print(
            f"| {k + 1} | {single:.1f} | {', '.join(f'{v:.1f}' for v in each)} | {sum(each):.1f} | "
            f"{sum(each) / single:.2f} |"
        )


if __name__ == "__main__":
    main()
