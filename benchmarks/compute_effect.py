"""Effect of a compute setting (conf/compute/) on what is learned: final test mIoU over seeds, paired.

The per-seed results live in ``docs/benchmarks/compute/<setting>/s<seed>.json`` (each a sweep job's
``metrics/summary.json`` plus the best validation mIoU of each re-training, committed). ``--collect``
copies them from finished sweep folders; without it the script prints, from the committed files only:
per setting the mean final test mIoU (and the mean validation mIoU of the re-trainings) with its 95 %
t-interval (ddof = 1), the paired per-seed difference of every setting against the reference, and
the seconds per job (measured on the idle 2-core machine, tracking off).

Usage:
    python benchmarks/compute_effect.py --collect fp32=sweeps/base_fp32 bf16=sweeps/bf16
    python benchmarks/compute_effect.py [--reference fp32]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from pathlib import Path

from scipy import stats

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "benchmarks" / "compute"


def collect(pairs: list[str]) -> None:
    """Copy ``<job>/metrics/summary.json`` of every finished job of each ``setting=sweep folder``, with the
    best validation mIoU of each re-trained model (``data/models/model_ii/metrics.json``, ii >= 1)."""
    for pair in pairs:
        setting, _, folder = pair.partition("=")
        if not folder:
            sys.exit(f"--collect expects setting=sweep_folder, got {pair!r}")
        found = 0
        for summary in sorted(Path(folder).glob("*-s*/metrics/summary.json")):
            seed = summary.parent.parent.name.rsplit("-s", 1)[1]
            target = RESULTS / setting / f"s{seed}.json"
            target.parent.mkdir(parents=True, exist_ok=True)
            record = json.loads(summary.read_text())
            models = sorted((summary.parent.parent / "data" / "models").glob("model_*/metrics.json"))[1:]
            record["retrain_val_miou"] = [json.loads(m.read_text())["val"]["miou"] for m in models]
            job = summary.parent.parent / "job.json"
            record["job_seconds"] = json.loads(job.read_text())["seconds"] if job.exists() else {}
            target.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
            found += 1
        print(f"{setting}: {found} finished jobs from {folder}")


def load(key: str = "final") -> dict[str, dict[int, float]]:
    """{setting: {seed: value}} from the committed results: ``final`` test mIoU, or ``retrain_val`` (the
    mean over the re-trainings of their best validation mIoU)."""
    out: dict[str, dict[int, float]] = {}
    for folder in sorted(p for p in RESULTS.iterdir() if p.is_dir()):
        values = {}
        for f in sorted(folder.glob("s*.json")):
            record = json.loads(f.read_text())
            if key == "final":
                values[int(f.stem[1:])] = float(record["final"]["miou"])
            else:
                values[int(f.stem[1:])] = statistics.fmean(record["retrain_val_miou"])
        out[folder.name] = values
    return out


def interval(values: list[float]) -> tuple[float, float]:
    """Mean and half-width of the two-sided 95 % t-interval (ddof = 1); half-width nan for n < 2."""
    mean = statistics.fmean(values)
    if len(values) < 2:
        return mean, math.nan
    half = stats.t.ppf(0.975, len(values) - 1) * statistics.stdev(values) / math.sqrt(len(values))
    return mean, float(half)


def pretrained(setting: str) -> str:
    """The pre-trained network a setting's jobs share: ``<name>_pretrain<k>`` is pretrain.seed k, else 0.
    Only settings on the same pre-trained network are paired."""
    return setting.split("_pretrain", 1)[1] if "_pretrain" in setting else "0"


def report(reference: str, key: str) -> None:
    results = load(key)
    if reference not in results:
        sys.exit(f"no results for the reference setting {reference!r} in {RESULTS} (have: {sorted(results)})")
    what = "final test mIoU" if key == "final" else "mean best validation mIoU of the 10 re-trainings"
    print(f"\n{what}:\n")
    print(f"| setting | seeds | per seed | mean +- 95 % CI | paired difference to `{reference}` +- 95 % CI |")
    print("|---|---|---|---|---|")
    ref = results[reference]
    for setting, per_seed in results.items():
        mean, half = interval(list(per_seed.values()))
        seeds = sorted(per_seed)
        values = ", ".join(f"{per_seed[s]:.3f}" for s in seeds)
        common = [s for s in seeds if s in ref]
        if setting == reference or not common or pretrained(setting) != pretrained(reference):
            paired = "-"
        else:
            d_mean, d_half = interval([per_seed[s] - ref[s] for s in common])
            paired = f"{d_mean:+.3f} +- {d_half:.3f} (n = {len(common)})"
        print(f"| `{setting}` | {len(seeds)} | {values} | {mean:.3f} +- {half:.3f} | {paired} |")


def seconds_table() -> None:
    """Median seconds per step kind of the jobs of each setting (their ``job.json``; shared stages excluded)."""
    print(
        "\nseconds per job (median over its seeds, robust to the one fp32 job that ran on a loaded machine; "
        "tile_dataset and pretrain shared, not included):\n"
    )
    print("| setting | seeds | missions | labels | re-trainings | evaluate | job |")
    print("|---|---|---|---|---|---|---|")
    for folder in sorted(p for p in RESULTS.iterdir() if p.is_dir()):
        jobs = [json.loads(f.read_text()).get("job_seconds", {}) for f in sorted(folder.glob("s*.json"))]
        jobs = [j for j in jobs if j]
        if not jobs:
            continue
        kinds = ("mission", "label", "retrain", "evaluate")
        means = [
            statistics.median(sum(v for k, v in j.items() if k.split("@")[0] == kind) for j in jobs) for kind in kinds
        ]
        cells = " | ".join(f"{m:.1f}" for m in means)
        print(f"| `{folder.name}` | {len(jobs)} | {cells} | {sum(means):.1f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--collect", nargs="+", metavar="SETTING=FOLDER", help="copy finished sweep jobs' results")
    parser.add_argument("--reference", default="fp32", help="the setting differences are taken against")
    args = parser.parse_args()
    if args.collect:
        collect(args.collect)
    report(args.reference, "final")
    report(args.reference, "retrain_val")
    seconds_table()


if __name__ == "__main__":
    main()
