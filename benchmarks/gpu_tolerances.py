"""Where the GPU check's agreement bounds come from, measured on the CPU alone.

* Rounding: float32 against float64 on the CPU (the size of the differences float32 kernels with
  another summation order, such as cuDNN's, produce), and TF32 emulated on the CPU (inputs and
  weights of every convolution rounded to TF32's 10-bit mantissa, products accumulated in float32)
  against float64.
* MC-dropout statistics: the RMS and BALD ratios of ``gpu_agreement.mc_statistics`` over many seed
  triples with every run on the CPU, i.e. their spread when the "device" samples exactly the CPU's
  distribution.

Prints Markdown tables; the results are in docs/benchmarks.md ("GPU check").

Usage: python benchmarks/gpu_tolerances.py [--px 64] [--batch 8] [--samples 50] [--triples 12] [--warm-steps 20]
       [--threads 1]
"""

from __future__ import annotations

import argparse
import copy
import statistics

import torch
from torch import nn

import gpu_agreement as ga


def to_tf32(t: torch.Tensor) -> torch.Tensor:
    """float32 rounded to nearest (ties to even) with a 10-bit mantissa, as TF32 tensor cores read it."""
    i = t.detach().float().contiguous().view(torch.int32)
    lsb = (i >> 13) & 1
    return ((i + 0x0FFF + lsb) & -8192).view(torch.float32)


def tf32_emulated(network: nn.Module) -> nn.Module:
    """A copy whose convolutions see TF32-rounded inputs and weights (float32 accumulation)."""
    net = copy.deepcopy(network)
    for m in net.modules():
        if isinstance(m, nn.Conv2d | nn.ConvTranspose2d):
            m.weight.data = to_tf32(m.weight.data)
            m.register_forward_pre_hook(lambda _m, args: (to_tf32(args[0]),))
    return net


def _max_abs(a: torch.Tensor, b: torch.Tensor) -> float:
    return float((a - b).abs().max())


def _rel_norm(a: torch.Tensor, b: torch.Tensor) -> float:
    return float((a - b).norm() / b.norm())


def rounding_rows(case: ga.SmallCase, samples: int) -> list[tuple[str, str, float]]:
    cpu = torch.device("cpu")
    ref64 = ga.deterministic_logits(case.network, case.images, cpu, torch.float64)
    out32 = ga.deterministic_logits(case.network, case.images, cpu)
    emu = ga.deterministic_logits(tf32_emulated(case.network), case.images, cpu)
    rows = []
    for name, out in (("float32", out32), ("TF32 emulated", emu)):
        rows.append((name, "deterministic logits: max |d| / max |ref|", ga._rel(out, ref64)))
        rows.append(
            (name, "deterministic probabilities: max |d|", float((out.softmax(1) - ref64.softmax(1)).abs().max()))
        )
    mc64 = ga.fixed_mask_mc_mean(case.network, case.images, samples, 11, cpu, torch.float64)
    mc32 = ga.fixed_mask_mc_mean(case.network, case.images, samples, 11, cpu)
    rows.append(("float32", f"MC T={samples} identical masks, mean probabilities: max |d|", _max_abs(mc32, mc64)))
    s64 = ga.training_step(case.network, case, cpu, dtype=torch.float64)
    s32 = ga.training_step(case.network, case, cpu)
    rows.append(("float32", "training step: loss rel", abs(s32.loss - s64.loss) / abs(s64.loss)))
    rows.append(("float32", "training step: gradients rel", _rel_norm(s32.grads, s64.grads)))
    rows.append(("float32", "training step: AdamW update rel", _rel_norm(s32.update, s64.update)))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--px", type=int, default=64)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--samples", type=int, default=50)
    parser.add_argument("--triples", type=int, default=12)
    parser.add_argument("--warm-steps", type=int, default=20)
    parser.add_argument("--threads", type=int, default=None)
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    case = ga.make_case(args.px, args.batch, seed=0, warm_steps=args.warm_steps)
    tol = ga.Tolerances()
    print(
        f"small case: {args.batch} images of {args.px} px, full-width ERFNet after {args.warm_steps} CPU steps, "
        f"T = {args.samples}\n"
    )
    print("| arithmetic vs float64 | quantity | measured |")
    print("|---|---|---|")
    for name, what, value in rounding_rows(case, args.samples):
        print(f"| {name} | {what} | {value:.2e} |", flush=True)
    rms, bald = [], []
    for k in range(args.triples):
        stats = ga.mc_statistics(case, torch.device("cpu"), args.samples, seeds=(3 * k + 1, 3 * k + 2, 3 * k + 3))
        rms.append(stats.rms_ratio)
        bald.append(stats.bald_ratio)
    print(f"\nMC statistics over {args.triples} seed triples, all on the CPU:\n")
    print("| ratio | min | mean | max | sd | bound |")
    print("|---|---|---|---|---|---|")
    for name, values, bound in (("RMS", rms, tol.mc_rms_ratio), ("BALD", bald, tol.mc_bald_ratio)):
        print(
            f"| {name} | {min(values):.3f} | {statistics.mean(values):.3f} | {max(values):.3f} | "
            f"{statistics.stdev(values):.3f} | [{bound[0]:g}, {bound[1]:g}] |"
        )


if __name__ == "__main__":
    main()
