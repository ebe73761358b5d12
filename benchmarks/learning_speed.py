"""Training and inference speed of the segmentation networks on this machine (CPU, or a GPU if present).

Measures images per second for a training step (forward, weighted cross-entropy, backward, AdamW) and
for inference (one deterministic pass; MC dropout with T samples batched vs T passes one at a time),
for the CPU defaults (64 px) and the paper scale (full-width ERFNet, 400 px). Prints a Markdown table;
results are recorded in docs/benchmarks.md.

Usage: python benchmarks/learning_speed.py [--device cpu|cuda] [--seconds 3]
"""

from __future__ import annotations

import argparse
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
    args = parser.parse_args()
    device = torch.device(args.device)
    sync = torch.cuda.synchronize if device.type == "cuda" else (lambda: None)
    print(f"device {device} ({torch.get_num_threads()} threads), MC dropout T = {args.samples}\n")
    print("| network | image px | batch | train img/s | infer img/s | MC batched img/s | MC one pass at a time img/s |")
    print("|---|---|---|---|---|---|---|")
    for name, make, size, batch in CONFIGS:
        row = measure(make, size, batch, args.samples, args.seconds, device, sync)
        print(f"| {name} | {size} | {batch} | " + " | ".join(f"{v:.1f}" for v in row) + " |", flush=True)


def measure(make, size: int, batch: int, samples: int, seconds: float, device: torch.device, sync) -> list[float]:
    """Images/s: training step, inference, MC dropout batched, MC dropout one pass at a time."""
    torch.manual_seed(0)
    net = make().to(device)
    opt = torch.optim.AdamW(net.parameters(), 1e-3)
    x = torch.rand(batch, 3, size, size, device=device)
    y = torch.randint(0, 6, (batch, size, size), device=device)
    w = torch.ones(6, device=device)

    def step():
        net.train()
        loss = F.cross_entropy(net(x), y, weight=w)
        opt.zero_grad()
        loss.backward()
        opt.step()

    train = batch / timed(step, seconds, sync)
    net.eval()
    with torch.inference_mode():
        infer = batch / timed(lambda: net(x), seconds, sync)
    images = (torch.rand(batch, size, size, 3) * 255).to(torch.uint8).numpy()
    cfg = InferenceConfig("mc_dropout", samples=samples, chunk_size=batch * samples)
    batched = batch / timed(lambda: predict([net], images, cfg, BALD.needs, device=device), seconds, sync)

    def sequential():
        with torch.inference_mode(), mc_dropout_mode(net):
            for _ in range(samples):
                torch.softmax(net(x), 1)

    return [train, infer, batched, batch / timed(sequential, seconds, sync)]


if __name__ == "__main__":
    main()
