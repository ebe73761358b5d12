"""Training and inference speed of the segmentation networks on this machine (CPU, or a GPU if present).

Measures images per second for a training step (forward, weighted cross-entropy, backward, AdamW) and
for inference (one deterministic pass; MC dropout with T samples through ``predict``, which batches the
T copies and computes the dropout-free prefix once per image, vs T full passes one at a time), for the
CPU defaults (64 px) and the paper scale (full-width ERFNet, 400 px), under each compute setting of
conf/compute/ (``fp32``: float32, NCHW; ``fast``: float32 training and bfloat16 inference, channels-last; ``bf16``:
bfloat16 autocast for both, channels-last). Prints a Markdown
table; results are recorded in docs/benchmarks.md.

Usage: python benchmarks/learning_speed.py [--device cpu|cuda] [--seconds 3] [--compute fp32 bf16] [--small]
"""

from __future__ import annotations

import argparse
import contextlib
import time

import torch
import torch.nn.functional as F

from ippal.acquisition.uncertainty import BALD
from ippal.learning.erfnet import ERFNet
from ippal.learning.inference import InferenceConfig, mc_dropout_mode, predict
from ippal.learning.unet import UNet

CONFIGS = [
    ("U-Net base 16 (default)", lambda: UNet(6, base=16, dropout=0.5), 64, 8),
    ("ERFNet width 0.5", lambda: ERFNet(6, width=0.5, dropout=0.3), 64, 8),
    ("ERFNet full width", lambda: ERFNet(6, width=1.0, dropout=0.5), 64, 8),
    ("U-Net base 16", lambda: UNet(6, base=16, dropout=0.5), 400, 4),
    ("ERFNet full width (paper)", lambda: ERFNet(6, width=1.0, dropout=0.5), 400, 4),
]


def timed(fn, seconds: float, sync) -> float:
    fn()
    fn()
    sync()
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        fn()
        n += 1
    sync()
    return (time.perf_counter() - start) / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--samples", type=int, default=8)
    parser.add_argument("--compute", nargs="+", choices=sorted(COMPUTE), default=list(COMPUTE))
    parser.add_argument("--small", action="store_true", help="only the 64 px rows")
    args = parser.parse_args()
    device = torch.device(args.device)
    sync = torch.cuda.synchronize if device.type == "cuda" else (lambda: None)
    print(f"device {device} ({torch.get_num_threads()} threads), MC dropout T = {args.samples}\n")
    print(
        "| network | image px | batch | compute | train img/s | infer img/s | MC (predict) img/s "
        "| MC one full pass at a time img/s |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, make, size, batch in CONFIGS:
        if args.small and size > 64:
            continue
        for compute in args.compute:
            row = measure(make, size, batch, args.samples, args.seconds, device, sync, *COMPUTE[compute])
            cells = " | ".join(f"{v:.1f}" for v in row)
            print(f"| {name} | {size} | {batch} | {compute} | {cells} |", flush=True)


COMPUTE = {
    "fp32": ("32-true", "32-true", False),
    "fast": ("32-true", "bf16-mixed", True),
    "bf16": ("bf16-mixed", "bf16-mixed", True),
}
"""The options of conf/compute/: (training precision, inference precision, channels_last)."""


def measure(
    make,
    size: int,
    batch: int,
    samples: int,
    seconds: float,
    device: torch.device,
    sync,
    train_precision: str = "32-true",
    infer_precision: str = "32-true",
    channels_last: bool = False,
) -> list[float]:
    """Images/s: training step, inference, MC dropout through ``predict``, MC one full pass at a time."""
    torch.manual_seed(0)
    layout = torch.channels_last if channels_last else torch.contiguous_format
    net = make().to(device).to(memory_format=layout)
    opt = torch.optim.AdamW(net.parameters(), 1e-3)
    x = torch.rand(batch, 3, size, size, device=device).contiguous(memory_format=layout)
    y = torch.randint(0, 6, (batch, size, size), device=device)
    w = torch.ones(6, device=device)

    def cast(precision: str):
        if precision == "bf16-mixed":
            return torch.autocast(device.type, dtype=torch.bfloat16)
        return contextlib.nullcontext()

    def step():
        net.train()
        with cast(train_precision):
            loss = F.cross_entropy(net(x).float(), y, weight=w)
        opt.zero_grad()
        loss.backward()
        opt.step()

    train = batch / timed(step, seconds, sync)
    net.eval()
    with torch.inference_mode(), cast(infer_precision):
        infer = batch / timed(lambda: net(x), seconds, sync)
    images = (torch.rand(batch, size, size, 3) * 255).to(torch.uint8).numpy()
    chunk = batch * samples
    cfg = InferenceConfig(
        "mc_dropout", samples=samples, chunk_size=chunk, precision=infer_precision, channels_last=channels_last
    )
    batched = batch / timed(lambda: predict([net], images, cfg, BALD.needs, device=device), seconds, sync)
    net.to(memory_format=layout)  # predict hands the network back in the standard layout

    def sequential():
        with torch.inference_mode(), mc_dropout_mode(net), cast(infer_precision):
            for _ in range(samples):
                torch.softmax(net(x).float(), 1)

    return [train, infer, batched, batch / timed(sequential, seconds, sync)]


if __name__ == "__main__":
    main()
