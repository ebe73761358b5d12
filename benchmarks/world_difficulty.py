"""Is the default world hard enough that *where* training images are taken matters?

Trains a small fully convolutional network from scratch on N images taken
  (a) all inside one district type (each type in turn, and their mean),
  (b) uniformly at random over the whole flight world,
  (c) stratified: the same number from every district type,
and evaluates each on the test set (holdout terrain the flights never see). Repeated over seeds;
prints a table of mIoU and pixel accuracy (mean +- std), plus larger N for (b) to show that the task
does not saturate.

Usage (after `dvc repro tile_dataset`, from the project root):
    python benchmarks/world_difficulty.py [--n 30] [--seeds 3] [--steps 400]
Results are recorded in docs/world.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ippal.core.imageset import ImageSet
from ippal.pipeline.layout import Layout
from ippal.uav.camera import Camera, CameraConfig
from ippal.world.world import World


class SmallFCN(nn.Module):
    """Three resolution levels, ~0.2 M parameters, receptive field ~60 px."""

    def __init__(self, classes: int, width: int = 16) -> None:
        super().__init__()

        def block(cin, cout, dilation=1):
            return nn.Sequential(
                nn.Conv2d(cin, cout, 3, padding=dilation, dilation=dilation),
                nn.BatchNorm2d(cout),
                nn.ReLU(inplace=True),
            )

        self.enc1 = nn.Sequential(block(3, width), block(width, width))
        self.enc2 = nn.Sequential(block(width, 2 * width), block(2 * width, 2 * width))
        self.enc3 = nn.Sequential(block(2 * width, 3 * width, 2), block(3 * width, 3 * width, 4))
        self.head = nn.Conv2d(width + 2 * width + 3 * width, classes, 1)

    def forward(self, x):
        e1 = self.enc1(x)
        e2 = self.enc2(F.max_pool2d(e1, 2))
        e3 = self.enc3(F.max_pool2d(e2, 2))
        size = e1.shape[-2:]
        cat = torch.cat(
            [e1, F.interpolate(e2, size=size, mode="bilinear"), F.interpolate(e3, size=size, mode="bilinear")], 1
        )
        return self.head(cat)


def to_tensor(images: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(images).permute(0, 3, 1, 2).float().div(255.0)


def train(images, labels, classes, steps, seed, batch=16):
    torch.manual_seed(seed)
    gen = np.random.default_rng(seed)
    model = SmallFCN(classes)
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, 3e-3, total_steps=steps)
    x_all, y_all = to_tensor(images), torch.from_numpy(labels).long()
    model.train()
    for _ in range(steps):
        idx = gen.integers(0, len(x_all), batch)
        x, y = x_all[idx], y_all[idx]
        if gen.random() < 0.5:
            x, y = x.flip(-1), y.flip(-1)
        k = int(gen.integers(0, 4))
        x, y = torch.rot90(x, k, (-2, -1)), torch.rot90(y, k, (-2, -1))
        loss = F.cross_entropy(model(x), y, ignore_index=255)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
    return model


@torch.no_grad()
def evaluate(model, images, labels, classes):
    model.eval()
    pred = torch.cat([model(to_tensor(images[i : i + 64])).argmax(1) for i in range(0, len(images), 64)]).numpy()
    valid = labels != 255
    cm = np.bincount(labels[valid].astype(np.int64) * classes + pred[valid], minlength=classes**2)
    cm = cm.reshape(classes, classes)
    tp = np.diag(cm)
    union = cm.sum(0) + cm.sum(1) - tp
    present = union > 0
    return float((tp[present] / union[present]).mean()), float(tp.sum() / cm.sum())


def district_at(world: World, poses: np.ndarray) -> np.ndarray:
    cols = np.clip((poses[:, 0] / world.gsd_m).astype(int), 0, world.size_px[0] - 1)
    rows = np.clip((poses[:, 1] / world.gsd_m).astype(int), 0, world.size_px[1] - 1)
    return world.regions[rows, cols]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=".")
    parser.add_argument("--n", type=int, default=30, help="training images per run")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--large", type=int, nargs="*", default=[100, 300], help="larger N for 'uniform'")
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    layout = Layout(Path(args.root).resolve())
    world = World.load(layout.world)
    test = ImageSet.load(layout.set("test"), require_labels=True)
    h, w = test.image_size
    import yaml

    cam_cfg = yaml.safe_load((Path(args.root) / "params.yaml").read_text())["uav"]["camera"]
    camera = Camera(
        CameraConfig(altitude_m=cam_cfg["altitude_m"], fov_deg=tuple(cam_cfg["fov_deg"]), resolution_px=(w, h))
    )
    classes = world.classes.num_classes
    fw, fh = camera.footprint_size_m()
    wm, hm = world.size_m
    rows = []
    started = time.time()
    for seed in range(args.seeds):
        rng = np.random.default_rng(1000 + seed)
        pool = np.stack(
            [
                rng.uniform(fw / 2, wm - fw / 2, 6000),
                rng.uniform(fh / 2, hm - fh / 2, 6000),
                np.full(6000, camera.config.altitude_m),
            ],
            1,
        )
        district = district_at(world, pool)
        names = world.region_names
        picks = {}
        for d in np.unique(district):
            candidates = np.flatnonzero(district == d)
            if len(candidates) >= args.n:
                picks[f"one district: {names[d]}"] = rng.choice(candidates, args.n, replace=False)
        picks["uniform over the world"] = rng.choice(len(pool), args.n, replace=False)
        per = args.n // len(np.unique(district)) + 1
        picks["stratified by district"] = np.concatenate(
            [
                rng.choice(np.flatnonzero(district == d), per, replace=len(np.flatnonzero(district == d)) < per)
                for d in np.unique(district)
            ]
        )[: args.n]
        for n_large in args.large:
            picks[f"uniform, N={n_large}"] = rng.choice(len(pool), n_large, replace=False)
        for name, idx in picks.items():
            images, labels, _ = camera.capture_many(world, pool[idx])
            model = train(images, labels, classes, args.steps, seed)
            miou, acc = evaluate(model, test.images, test.labels, classes)
            rows.append((name, len(idx), seed, miou, acc))
            print(f"  seed {seed} {name:28s} N={len(idx):4d} mIoU {miou:.3f} acc {acc:.3f}", file=sys.stderr)
    print(
        f"\nSmall FCN trained from scratch, {args.steps} steps x batch 16, test set {len(test)} holdout images "
        f"({w}x{h} px), {args.seeds} seeds, {time.time() - started:.0f} s\n"
    )
    print("| training images | N | mIoU (mean ± std) | pixel accuracy |")
    print("|---|---|---|---|")
    single = [r for r in rows if r[0].startswith("one district")]
    groups = {name: [r for r in rows if r[0] == name] for name in dict.fromkeys(r[0] for r in rows)}
    groups["mean over single districts"] = single
    for name, sel in groups.items():
        m = np.array([r[3] for r in sel])
        a = np.array([r[4] for r in sel])
        print(f"| {name} | {sel[0][1]} | {m.mean():.3f} ± {m.std():.3f} | {a.mean():.3f} ± {a.std():.3f} |")


if __name__ == "__main__":
    main()
