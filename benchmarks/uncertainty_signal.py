"""Which uncertainty score ranks the misclassified test pixels above the correct ones (issue 12)?

For existing models of a finished run (default: models 0, 5 and 10 of /work/main, read only) and its
test set, prints a Markdown table: per model and inference configuration the error rate and ECE of the
mean prediction, and the AUROC for "pixel misclassified by the argmax of the mean prediction"
(:mod:`ippal.acquisition.signal`, exact, ties as average ranks; 0.5 = chance) of three scores:

* BALD = H[mean_t p_t] - mean_t H[p_t] (MC dropout only),
* predictive entropy H[mean_t p_t],
* max-softmax 1 - max_c mean_t p_t.

Configurations: a deterministic pass; MC dropout with T = 8 and T = 32 (the first 8 of the 32 sampled
passes form T = 8, so the two share their masks); each with the logits divided by 1 (none) and by a
temperature fitted per model on ``--val`` (the deterministic pass's pixel NLL minimised over a
log-spaced grid; cheap: one pass over the validation set).

Usage: python benchmarks/uncertainty_signal.py [--models 0 5 10] [--root /work/main/data]
Results are recorded in docs/learning.md ("Uncertainty signal").
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from ippal.acquisition.signal import UncertaintySignal
from ippal.core.imageset import ImageSet
from ippal.core.seeding import derive_seed
from ippal.learning.inference import entropy, mc_dropout_mode, mc_split, repeat_state, to_input
from ippal.learning.models import load_checkpoint

SAMPLES = (8, 32)
SCORES = ("bald", "entropy", "max_softmax")


@torch.inference_mode()
def deterministic_logits(model: torch.nn.Module, images: np.ndarray, batch: int = 32) -> torch.Tensor:
    """(N, K, H, W) logits of the network in evaluation mode."""
    model.eval()
    return torch.cat([model(to_input(images[s : s + batch])) for s in range(0, len(images), batch)])


def fit_temperature(logits: torch.Tensor, labels: np.ndarray, ignore: int) -> float:
    """The temperature (0.25 to 16, log-spaced grid of 61) minimising the pixel NLL of softmax(logits / t)."""
    target = torch.as_tensor(labels).long()
    valid = target != ignore
    z = logits.permute(0, 2, 3, 1)[valid]
    t_valid = target[valid]
    grid = np.exp(np.linspace(np.log(0.25), np.log(16.0), 61))
    nll = [float(torch.nn.functional.cross_entropy(z / t, t_valid)) for t in grid]
    return float(grid[int(np.argmin(nll))])


@torch.inference_mode()
def mc_statistics(
    model: torch.nn.Module, images: np.ndarray, temperatures: list[float], images_per_batch: int = 2
) -> dict[tuple[int, float], tuple[torch.Tensor, torch.Tensor]]:
    """Per (T, temperature): mean probabilities (N, K, H, W) and mean per-sample entropy (N, H, W).

    The 32 passes of an image run as one batch of adjacent copies (Dropout2d draws a mask per copy);
    T = 8 uses the first 8 of them.
    """
    prefix, suffix = mc_split(model)
    out: dict[tuple[int, float], tuple[list, list]] = {(t, tau): ([], []) for t in SAMPLES for tau in temperatures}
    with mc_dropout_mode(model):
        for s in range(0, len(images), images_per_batch):
            x = to_input(images[s : s + images_per_batch])
            n = x.shape[0]
            logits = suffix(repeat_state(prefix(x), max(SAMPLES)))
            logits = logits.view(n, max(SAMPLES), *logits.shape[1:])
            for tau in temperatures:
                p = torch.softmax(logits / tau, dim=2)
                h = entropy(p, dim=2)
                for t in SAMPLES:
                    out[(t, tau)][0].append(p[:, :t].mean(1))
                    out[(t, tau)][1].append(h[:, :t].mean(1))
    return {key: (torch.cat(probs), torch.cat(ents)) for key, (probs, ents) in out.items()}


def signal_row(probs: torch.Tensor, mean_entropy: torch.Tensor | None, labels: np.ndarray, ignore: int) -> dict:
    """Error rate, ECE and the AUROC of each score for the mean prediction ``probs``."""
    h = entropy(probs)
    scores = {"entropy": h, "max_softmax": 1.0 - probs.max(1).values}
    if mean_entropy is not None:
        scores["bald"] = torch.clamp(h - mean_entropy, min=0.0)
    row: dict = {}
    for name, score in scores.items():
        sig = UncertaintySignal(probs.shape[1], ignore)
        sig.update(probs, score, labels)
        r = sig.compute()
        row.update(error_rate=r["error_rate"], ece=r["ece"])
        row[name] = r["auroc"]
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", type=Path, default=Path("/work/main/data"), help="a finished run's data/")
    parser.add_argument("--models", type=int, nargs="+", default=[0, 5, 10])
    parser.add_argument("--test", default="test", help="image set under <root>/sets/ to measure on")
    parser.add_argument("--val", default="val", help="image set under <root>/sets/ to fit the temperature on")
    parser.add_argument("--images", type=int, default=None, help="first N test images (default: all)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    test = ImageSet.load(args.root / "sets" / args.test, require_labels=True)
    if args.images is not None:
        test = test.subset(np.arange(min(args.images, len(test))))
    val = ImageSet.load(args.root / "sets" / args.val, require_labels=True)
    ignore = int(test.meta["classes"].get("ignore_index", 255))
    assert test.labels is not None and val.labels is not None
    started = time.perf_counter()
    print(f"{len(test)} test images ({args.root / 'sets' / args.test}), temperature fitted on {len(val)} {args.val}")
    print("images; AUROC of each score for misclassified pixels (0.5 = chance)\n")
    print("| model | labelled images | inference | temperature | error rate | ECE | BALD | entropy | 1 - max p |")
    print("|---|---|---|---|---|---|---|---|---|")
    for k in args.models:
        checkpoint = load_checkpoint(args.root / "models" / f"model_{k:02d}" / "model.pt")
        model = checkpoint.members[0]
        labelled = int(checkpoint.meta.get("train_images", 0)) if k > 0 else 0
        tau = fit_temperature(deterministic_logits(model, val.images), val.labels, ignore)
        temperatures = [1.0] + ([tau] if abs(tau - 1.0) > 1e-6 else [])
        logits = deterministic_logits(model, test.images)
        rows = [
            ("deterministic", t, signal_row(torch.softmax(logits / t, 1), None, test.labels, ignore))
            for t in temperatures
        ]
        torch.manual_seed(derive_seed(args.seed, "uncertainty_signal", k))
        stats = mc_statistics(model, test.images, temperatures)
        for t in SAMPLES:
            for tau_ in temperatures:
                probs, mean_h = stats[(t, tau_)]
                rows.append((f"MC dropout T = {t}", tau_, signal_row(probs, mean_h, test.labels, ignore)))
        for name, t, r in rows:
            cells = [f"{r[s]:.3f}" if s in r else "-" for s in SCORES]
            temp = "1 (none)" if t == 1.0 else f"{t:.2f} (fitted on {args.val})"
            print(
                f"| {k} | {labelled} | {name} | {temp} | {r['error_rate']:.3f} | {r['ece']:.3f} | "
                + " | ".join(cells)
                + " |",
                flush=True,
            )
    print(f"\n{time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
