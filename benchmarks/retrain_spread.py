"""Spread of re-training one labelled set: how much test mIoU moves with the training seed alone.

Re-trains the labelled sets of a finished run (``data/labelled/labelled_ii`` of its working copy, which
``retrain@ii`` trained ``model_{ii+1}`` on) from its pre-trained network, once per seed, under a training
config (the run's ``train`` section with ``key=value`` overrides), and evaluates each network on the
test set with one pass (``deterministic``, the study evaluator) and with MC dropout (T = 8). One JSON per
(variant, iteration, seed) in ``docs/benchmarks/retrain_spread/<variant>/``; a finished one is never run
again, so an interrupted measurement resumes. A variant may instead re-train the same images with other
labels (``measure``'s ``relabel``, e.g. ``benchmarks/clutter_materials.py --control``) or with more images
(``--rehearse N``: N images of the run's pre-training set added to every labelled set, the same N for every
seed): its records say so (``labels``) and it pairs with the plain variant like an override, never
standing in for it.

Without ``--variant`` the script prints, from the committed files only, per variant: per iteration the
mean test mIoU with its 95 % t-interval and the standard deviation over seeds, and the superset losses:
for consecutive iterations i -> i + 1 (a superset of labelled images), over all seed pairs (the
pipeline draws an independent seed per iteration), the share of pairs where i + 1 scores more than
0.02 below i, the mean loss, and the mean test mIoU paired (the same labelled set, by its md5, and the
same seed) with the reference of its run: the variant without overrides measured on the most of the
same sets. Then per variant and iteration the mean IoU of each class with its share of the labelled
pixels (recorded with each result; "-" for results measured before it was).

Usage:
    python benchmarks/retrain_spread.py --variant baseline --run . --iterations 5 6 7 8 9 --seeds 0 1 2 3 4
    python benchmarks/retrain_spread.py --variant steps600 train.max_steps=600 ...
    python benchmarks/retrain_spread.py --variant rehearse68 --rehearse 68 --run <run> --iterations 0 1
    python benchmarks/retrain_spread.py            # the tables
"""

from __future__ import annotations

import argparse
import itertools
import json
import logging
import math
import statistics
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Callable

    from ippal.core.imageset import ImageSet
    from ippal.learning.models import Checkpoint
    from ippal.pipeline.layout import Layout

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "benchmarks" / "retrain_spread"
DROP = 0.02

logger = logging.getLogger("retrain_spread")


def measure(
    run: Path,
    variant: str,
    overrides: list[str],
    iterations: list[int],
    seeds: list[int],
    relabel: tuple[str, Callable[[ImageSet], ImageSet]] | None = None,
    measure_more: Callable[[Checkpoint], dict[str, object]] | None = None,
) -> None:
    """Re-train and evaluate every missing (iteration, seed) of ``variant``; write one JSON each.

    ``relabel``: (what it does, a function that changes a labelled set's labels or images before training),
    for a variant that re-trains the same set otherwise; recorded as ``labels``. ``measure_more``: a
    function of each re-trained network whose entries are added to its record (more test measurements).

    A result already in the variant's folder is kept, and refused (SystemExit) where it was trained on
    another labelled set than this run's: a variant's folder holds one run's sets, so another run needs
    another variant name."""
    import yaml
    from omegaconf import OmegaConf

    from ippal.core.atomic import atomic_write_text
    from ippal.core.imageset import ImageSet
    from ippal.core.seeding import derive_seed
    from ippal.learning.inference import InferenceConfig
    from ippal.learning.models import load_checkpoint
    from ippal.learning.training import fit
    from ippal.pipeline.common import dropout_rate, evaluate_checkpoint, network_spec, set_threads, train_config
    from ippal.pipeline.layout import Layout

    set_threads()
    params = OmegaConf.load(run / "params.yaml")
    for item in overrides:
        key, _, value = item.partition("=")
        OmegaConf.update(params, key, yaml.safe_load(value), force_add=True)
    layout = Layout(run)
    cfg = train_config(params, "train")
    val = ImageSet.load(layout.set("val"), require_labels=True)
    test = ImageSet.load(layout.set("test"), require_labels=True)
    ignore = int(test.meta["classes"].get("ignore_index", 255))
    lock = yaml.safe_load((run / "dvc.lock").read_text()) if (run / "dvc.lock").exists() else {}
    out_dir = RESULTS / variant
    out_dir.mkdir(parents=True, exist_ok=True)
    for iteration, seed in itertools.product(iterations, seeds):
        target = out_dir / f"i{iteration:02d}_s{seed}.json"
        labelled_md5 = _lock_md5(lock, f"data/labelled/labelled_{iteration:02d}") or _files_md5(
            layout.labelled(iteration)
        )
        if target.exists():
            refuse_another_set(target, labelled_md5, f"labelled_{iteration:02d} of {run}")
            _add_class_share(target, layout, iteration, labelled_md5)
            continue
        labelled = ImageSet.load(layout.labelled(iteration), require_labels=True)
        if relabel is not None:
            labelled = relabel[1](labelled)
        classes = labelled.meta["classes"]["names"]
        checkpoint = load_checkpoint(layout.model(0) / "model.pt", network_spec(params), classes)
        result = fit(
            checkpoint,
            labelled,
            val,
            cfg,
            ignore,
            derive_seed(seed, "retrain", iteration),
            dropout_rate(params),
            label=f"{variant} i{iteration} s{seed}",
        )
        record = {
            "variant": variant,
            "overrides": overrides,
            **({"labels": relabel[0]} if relabel is not None else {}),
            "iteration": iteration,
            "seed": seed,
            "labelled_images": len(labelled),
            "labelled_md5": labelled_md5,
            "labelled_class_share": class_share(labelled),
            "steps": result.steps,
            "best_step": result.best["step"],
            "val_miou": result.best["miou"],
            "seconds": round(result.seconds, 1),
        }
        for name, inference in (
            ("deterministic", InferenceConfig(method="deterministic")),
            ("mc8", InferenceConfig(method="mc_dropout", samples=8)),
        ):
            metrics = evaluate_checkpoint(
                checkpoint, test, inference, ignore, seed=derive_seed(seed, "evaluate", iteration)
            )
            record[name] = {"miou": metrics["miou"], "per_class_iou": metrics["per_class_iou"]}
        if measure_more is not None:
            record.update(measure_more(checkpoint))
        atomic_write_text(target, json.dumps(record, indent=2, sort_keys=True) + "\n")
        logger.info(
            f"{variant} i{iteration} s{seed}: {len(labelled)} images, {result.steps} steps, "
            f"{result.seconds:.0f} s, test mIoU {record['deterministic']['miou']:.3f} (1 pass), "
            f"{record['mc8']['miou']:.3f} (MC 8)"
        )


def rehearsal(run: Path, images: int) -> tuple[str, Callable[[ImageSet], ImageSet]]:
    """``measure``'s ``relabel`` that adds ``images`` images of the run's pre-training set (drawn without
    replacement by a fixed seed, so every seed and set gets the same ones) to a labelled set."""
    import numpy as np

    from ippal.core.imageset import ImageSet
    from ippal.pipeline.layout import Layout

    pretrain = ImageSet.load(Layout(run).set("pretrain"), require_labels=True)
    if not 0 < images <= len(pretrain):
        raise SystemExit(f"--rehearse {images}: expected 1 to {len(pretrain)} (the images of {run}'s pre-training set)")
    chosen = np.sort(np.random.default_rng(0).choice(len(pretrain), images, replace=False))
    added = pretrain.subset(chosen)
    return f"plus {images} pre-training images (rehearsal)", lambda labelled: labelled.concatenate(added)


def refuse_another_set(target: Path, labelled_md5: str, what: str) -> None:
    """SystemExit where the finished result ``target`` was trained on another labelled set than ``what``
    (whose md5 is ``labelled_md5``): a variant's folder holds the results of one run's sets."""
    done = json.loads(target.read_text()).get("labelled_md5")
    if done and done != labelled_md5:
        raise SystemExit(
            f"{target}: measured on another labelled set ({done}) than {what} ({labelled_md5}); "
            "measure this run as another --variant"
        )


def class_share(labelled: ImageSet) -> dict[str, float]:
    """Each class's share of the labelled (not ignored) pixels of ``labelled``."""
    import numpy as np

    names = labelled.meta["classes"]["names"]
    ignore = int(labelled.meta["classes"].get("ignore_index", 255))
    labels = labelled.labels
    counts = np.bincount(labels[labels != ignore].ravel(), minlength=len(names))[: len(names)]
    return {name: round(float(c) / max(int(counts.sum()), 1), 6) for name, c in zip(names, counts, strict=True)}


def _add_class_share(target: Path, layout: Layout, iteration: int, labelled_md5: str | None) -> None:
    """Give a result measured before shares were recorded its labelled set's class shares, if the run's set
    is the one it was trained on (same md5)."""
    from ippal.core.atomic import atomic_write_text
    from ippal.core.imageset import ImageSet

    record = json.loads(target.read_text())
    if "labelled_class_share" in record or labelled_md5 is None or record.get("labelled_md5") != labelled_md5:
        return
    record["labelled_class_share"] = class_share(ImageSet.load(layout.labelled(iteration), require_labels=True))
    atomic_write_text(target, json.dumps(record, indent=2, sort_keys=True) + "\n")


def _files_md5(folder: Path) -> str:
    """``files:<md5>`` of a labelled set's files (names and bytes, in name order): its identity in a run
    without a ``dvc.lock`` (a sweep job's folder), where DVC's own md5 is not recorded."""
    import hashlib

    digest = hashlib.md5()
    for path in sorted(p for p in folder.iterdir() if p.is_file()):
        digest.update(path.name.encode() + b"\0")
        digest.update(path.read_bytes())
    return "files:" + digest.hexdigest()


def _lock_md5(lock: dict, path: str) -> str | None:
    """The md5 dvc.lock records for output ``path`` (which labelled set was re-trained)."""
    for stage in lock.get("stages", {}).values():
        for out in stage.get("outs", []):
            if out.get("path") == path:
                return out.get("md5")
    return None


def interval(values: list[float]) -> tuple[float, float]:
    """Mean and half-width of the 95 % t-interval (ddof = 1)."""
    from scipy import stats

    mean = statistics.fmean(values)
    if len(values) < 2:
        return mean, math.nan
    return mean, float(stats.t.ppf(0.975, len(values) - 1) * statistics.stdev(values) / math.sqrt(len(values)))


def load() -> dict[str, dict[int, dict[int, dict]]]:
    """{variant: {iteration: {seed: record}}} from the committed files."""
    out: dict[str, dict[int, dict[int, dict]]] = {}
    for folder in sorted(p for p in RESULTS.iterdir() if p.is_dir()) if RESULTS.exists() else []:
        for f in sorted(folder.glob("i*_s*.json")):
            r = json.loads(f.read_text())
            out.setdefault(folder.name, {}).setdefault(r["iteration"], {})[r["seed"]] = r
    return out


def superset_losses(by_iteration: dict[int, dict[int, dict]], evaluator: str) -> tuple[int, int, float]:
    """(pairs losing more than DROP, pairs, mean loss) over consecutive iterations and all seed pairs."""
    losses = []
    iterations = sorted(by_iteration)
    for a, b in itertools.pairwise(iterations):
        if b != a + 1:
            continue
        for ra, rb in itertools.product(by_iteration[a].values(), by_iteration[b].values()):
            losses.append(ra[evaluator]["miou"] - rb[evaluator]["miou"])
    if not losses:
        return 0, 0, math.nan
    return sum(loss > DROP for loss in losses), len(losses), statistics.fmean(losses)


def _by_set_and_seed(by_iteration: dict[int, dict[int, dict]]) -> dict[tuple[str, int], dict]:
    """{(labelled set md5, seed): record} of one variant (records without an md5 are left out)."""
    return {
        (r["labelled_md5"], seed): r
        for runs in by_iteration.values()
        for seed, r in runs.items()
        if r.get("labelled_md5")
    }


def overrides_of(by_iteration: dict[int, dict[int, dict]]) -> list[str]:
    """What one variant changed (the same in each of its records): its params overrides, and ``labels: ...``
    where it re-trained the sets with other labels."""
    first = next(iter(next(iter(by_iteration.values())).values()))
    return [*first["overrides"], *([f"labels: {first['labels']}"] if first.get("labels") else [])]


def reference_of(variant: str, data: dict[str, dict[int, dict[int, dict]]]) -> str | None:
    """The variant without overrides (its run's own config) that shares the most (set, seed) pairs with
    ``variant``; None for a variant without overrides itself, or when none shares any."""
    if not overrides_of(data[variant]):
        return None
    mine = set(_by_set_and_seed(data[variant]))
    best, shared = None, 0
    for other, by_iteration in data.items():
        n = len(mine & set(_by_set_and_seed(by_iteration)))
        if other != variant and not overrides_of(by_iteration) and n > shared:
            best, shared = other, n
    return best


def report(evaluator: str) -> None:
    data = load()
    if not data:
        sys.exit(f"no results in {RESULTS}; run with --variant first")
    print(f"Test mIoU of re-training one labelled set with different seeds (evaluator: {evaluator})\n")
    print(
        "| variant | iteration | images | seeds | mean mIoU +- 95 % CI | sd | min-max | val mIoU | steps | s/run "
        "| paired vs its reference +- 95 % CI |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for variant, by_iteration in data.items():
        reference = reference_of(variant, data)
        for iteration, runs in sorted(by_iteration.items()):
            values = [r[evaluator]["miou"] for r in runs.values()]
            mean, half = interval(values)
            sd = statistics.stdev(values) if len(values) > 1 else math.nan
            first = next(iter(runs.values()))
            print(
                f"| {variant} | {iteration} | {first['labelled_images']} | {len(values)} | {mean:.3f} +- {half:.3f} "
                f"| {sd:.3f} | {min(values):.3f}-{max(values):.3f} "
                f"| {statistics.fmean(r['val_miou'] for r in runs.values()):.3f} "
                f"| {statistics.fmean(r['steps'] for r in runs.values()):.0f} "
                f"| {statistics.fmean(r['seconds'] for r in runs.values()):.0f} "
                f"| {_paired(by_iteration, iteration, data, reference, evaluator)} |"
            )
    print(f"\nSuperset losses: re-training on iteration i + 1's superset scoring > {DROP} below iteration i\n")
    print(
        "| variant | pairs losing > 0.02 | share | mean loss (i - (i+1)) | pooled sd over seeds "
        "| mean mIoU paired vs its reference (same set and seed) +- 95 % CI |"
    )
    print("|---|---|---|---|---|---|")
    for variant, by_iteration in data.items():
        bad, pairs, mean_loss = superset_losses(by_iteration, evaluator)
        sds = [
            statistics.stdev([r[evaluator]["miou"] for r in runs.values()])
            for runs in by_iteration.values()
            if len(runs) > 1
        ]
        pooled = math.sqrt(statistics.fmean(s * s for s in sds)) if sds else math.nan
        share = bad / pairs if pairs else math.nan
        paired = _paired(by_iteration, None, data, reference_of(variant, data), evaluator)
        print(f"| {variant} | {bad} / {pairs} | {share:.2f} | {mean_loss:+.3f} | {pooled:.3f} | {paired} |")
    for classes, variants in class_sets(data, evaluator).items():
        class_tables({v: data[v] for v in variants}, list(classes), evaluator)


def _paired(
    by_iteration: dict[int, dict[int, dict]],
    iteration: int | None,
    data: dict[str, dict[int, dict[int, dict]]],
    reference: str | None,
    evaluator: str,
) -> str:
    """A variant's mean test mIoU paired with ``reference`` on the same labelled sets and seeds, over one
    ``iteration`` (None: all of them), with its 95 % t half-width; "-" without a reference or shared pairs."""
    if reference is None:
        return "-"
    theirs = _by_set_and_seed(data[reference])
    mine = _by_set_and_seed(by_iteration if iteration is None else {iteration: by_iteration[iteration]})
    diffs = [r[evaluator]["miou"] - theirs[key][evaluator]["miou"] for key, r in mine.items() if key in theirs]
    if not diffs:
        return "-"
    mean, half = interval(diffs)
    return f"vs {reference}: {mean:+.3f} +- {half:.3f} (n = {len(diffs)})"


def class_sets(data: dict[str, dict[int, dict[int, dict]]], evaluator: str) -> dict[tuple[str, ...], list[str]]:
    """{the classes of a world (sorted): its variants}: variants of different worlds have their own tables."""
    out: dict[tuple[str, ...], list[str]] = {}
    for variant, by_iteration in data.items():
        first = next(iter(next(iter(by_iteration.values())).values()))
        out.setdefault(tuple(sorted(first[evaluator]["per_class_iou"])), []).append(variant)
    return out


def class_tables(data: dict[str, dict[int, dict[int, dict]]], classes: list[str], evaluator: str) -> None:
    """The per-class tables of variants with the same ``classes``: sd over seeds, and mean IoU with shares."""
    print(f"\nPer-class IoU sd over seeds (mean over iterations): {', '.join(data)}\n")
    print("| variant | " + " | ".join(classes) + " |")
    print("|---|" + "---|" * len(classes))
    for variant, by_iteration in data.items():
        cells = []
        for name in classes:
            sds = [
                statistics.stdev([r[evaluator]["per_class_iou"][name] for r in runs.values()])
                for runs in by_iteration.values()
                if len(runs) > 1
            ]
            cells.append(f"{statistics.fmean(sds):.3f}" if sds else "-")
        print(f"| {variant} | " + " | ".join(cells) + " |")
    print("\nPer-class mean IoU over seeds, with the class's share of the labelled pixels\n")
    print("| variant | iteration | images | " + " | ".join(classes) + " |")
    print("|---|---|---|" + "---|" * len(classes))
    for variant, by_iteration in data.items():
        for iteration, runs in sorted(by_iteration.items()):
            share = next(iter(runs.values())).get("labelled_class_share")
            cells = []
            for name in classes:
                iou = statistics.fmean(r[evaluator]["per_class_iou"][name] for r in runs.values())
                cells.append(f"{iou:.3f} ({100 * share[name]:.1f} %)" if share else f"{iou:.3f} (-)")
            images = next(iter(runs.values()))["labelled_images"]
            print(f"| {variant} | {iteration} | {images} | " + " | ".join(cells) + " |")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--variant", help="measure this variant (name of its results folder)")
    parser.add_argument(
        "overrides",
        nargs="*",
        help="key=value overrides of the params (train.max_steps=600), before --iterations and --seeds",
    )
    parser.add_argument("--run", type=Path, default=Path("."), help="working copy of a finished run")
    parser.add_argument("--iterations", type=int, nargs="+", default=[5, 6, 7, 8, 9])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--evaluator", choices=("deterministic", "mc8"), default="deterministic")
    parser.add_argument(
        "--rehearse", type=int, metavar="N", help="with --variant: add N pre-training images to every labelled set"
    )
    args = parser.parse_args(argv)
    if args.variant:
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s", datefmt="%H:%M:%S")
        run = args.run.resolve()
        relabel = rehearsal(run, args.rehearse) if args.rehearse is not None else None
        measure(run, args.variant, args.overrides, args.iterations, args.seeds, relabel=relabel)
    else:
        report(args.evaluator)


if __name__ == "__main__":
    main()
