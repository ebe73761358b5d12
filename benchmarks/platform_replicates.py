"""How far apart are two platforms' results of one config? The committed records that ran twice.

A CPU result repeats bit for bit only on one kind of CPU (:mod:`ippal.config.platform`): on another, the
same config pre-trains another network and the whole chain drifts. Where a study ran a job again on a new
machine instead of copying the record of another (a seed ``sweep.other_platforms`` runs here), the records
hold the same config (its results digest) made on two platforms. This pairs every such record and prints
per pair the iteration-0 test mIoU (the pre-trained network), the final test mIoU and the AUC (mean mIoU
level, the study report's: over the labelled-image range both jobs measured), then over the pairs the
mean difference (new platform minus old) and its absolute value, the mean per seed and the 95 %
t-interval over seeds (the pairs of one seed share its two pre-trained networks: the seed, not the pair,
is the independent draw; the per-pair interval is kept in the JSON only), and, to
read them against, the spread over seeds of the same configs on the old platform (the standard deviation
of each config's AUC over its seeds, averaged). A difference between platforms of the size of the seed
spread says the platform is one more draw of the network, not a bias.

Everything is read from the committed records (``docs/studies/*/jobs/*.json``, and those a study's re-run on
another platform replaced there, kept under :data:`SUPERSEDED`); nothing runs. Each pair of platforms is
its own comparison (a config made on three gives a row to each of the three pairs).

Usage: python benchmarks/platform_replicates.py [--records docs/studies SUPERSEDED] [--json FILE]
Results: docs/benchmarks/platform_replicates.json, docs/sweeps.md (platforms).
"""

from __future__ import annotations

import argparse
import itertools
import json
import logging
import math
import statistics
import sys
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

from ippal.config.platform import label
from ippal.report.curves import mean_level
from ippal.report.records import FACTORS, JobRecord, load_record
from ippal.report.stats import t_interval

logger = logging.getLogger("benchmarks.platform_replicates")


SUPERSEDED = Path("docs/benchmarks/platform_replicates/superseded")
"""``<study>/jobs/*.json``: records that a study's re-run on another platform replaced in ``docs/studies`` (the
same job has the same record name), kept so that they still pair with the re-run: the synthetic labelling
study's 30 jobs of the Xeon (2026-12-15), run again on the AVX2 AMD EPYC from 2026-12-24, and the dubai
labelling study's 42 jobs of the AVX2 AMD EPYC (seeds 0-2; its seeds 1-2 run again on the family-26 AVX-512
AMD EPYC from 2026-12-24; seed 0's 18 are kept too, so that the folder holds that run whole), and the
planner studies' part 1 of the Xeon (21 jobs per world, seeds 0-2), run again or copied on the AVX-512 AMD
EPYC by the whole planner grid from 2026-12-24."""


def _record_paths(roots: Sequence[Path]) -> list[tuple[str, JobRecord]]:
    """(study, record) of every record under ``root/<study>/jobs/`` of each root with a results digest and a
    platform, each (study, digest, platform) once: a study's record kept under two roots is one job (the
    copies of a job in two studies stay: :func:`seed_spread` groups by study)."""
    out, seen = [], set()
    for root in roots:
        for path in sorted(Path(root).glob("*/jobs/*.json")):
            record = load_record(path)
            once = (path.parent.parent.name, record.results_digest, record.platform_key)
            if record.results_digest and record.platform is not None and once not in seen:
                seen.add(once)
                out.append((path.parent.parent.name, record))
    return out


def records_by_digest(roots: Sequence[Path]) -> dict[str, list[tuple[str, JobRecord]]]:
    """Every record of :func:`_record_paths`, as (study, record) per results digest."""
    out: dict[str, list[tuple[str, JobRecord]]] = defaultdict(list)
    for study, record in _record_paths(roots):
        out[record.results_digest].append((study, record))
    return out


def _auc(record: JobRecord, lo: float, hi: float) -> float:
    return mean_level(*record.curve("miou"), lo, hi)


def replicates(roots: Sequence[Path]) -> list[dict]:
    """One row per config and pair of platforms it was made on: the old platform's record (of the two, the
    one whose key more records hold) against the other's; a config with several records on one platform
    takes the first (copies of one job carry the same numbers)."""
    by_digest = records_by_digest(roots)
    counts: dict[str, int] = defaultdict(int)
    for entries in by_digest.values():
        for _, record in entries:
            counts[str(record.platform_key)] += 1
    rows = []
    for digest, entries in sorted(by_digest.items()):
        first: dict[str, tuple[str, JobRecord]] = {}
        for study, record in entries:
            first.setdefault(str(record.platform_key), (study, record))
        if len(first) < 2:
            continue
        ordered = sorted(first.values(), key=lambda e: (-counts[str(e[1].platform_key)], str(e[1].platform_key)))
        for (old_study, old), (new_study, new) in itertools.combinations(ordered, 2):
            rows.append(_row(digest, old_study, old, new_study, new))
    return rows


def _row(digest: str, old_study: str, old: JobRecord, new_study: str, new: JobRecord) -> dict:
    lo = max(old.curve("miou")[0][0], new.curve("miou")[0][0])
    hi = min(old.curve("miou")[0][-1], new.curve("miou")[0][-1])
    return {
        "job": new.name.split("-", 1)[1] if new.name.split("-", 1)[0].isdigit() else new.name,
        "config": {k: new.config.get(k) for k in ("planner", "acquisition", "dataset", "seed")},
        "digest": digest,
        "studies": [old_study, new_study],
        "platforms": [label(old.platform), label(new.platform)],
        "start_miou": [old.rows[0]["miou"], new.rows[0]["miou"]],
        "final_miou": [old.curve("miou")[1][-1], new.curve("miou")[1][-1]],
        "final_images": [old.rows[-1]["labelled_images"], new.rows[-1]["labelled_images"]],
        "auc_range": [lo, hi],
        "auc_miou": [_auc(old, lo, hi), _auc(new, lo, hi)],
    }


def seed_spread(roots: Sequence[Path], platform: str, worlds: set[str]) -> dict[str, float]:
    """Over the configs (all factors but the seed) of ``worlds`` with >= 2 seeds on ``platform`` (a label): the mean of
    their per-config standard deviations (ddof = 1) of final mIoU and of AUC (over the range all of that
    config's jobs measured), and how many configs."""
    groups: dict[tuple, list[JobRecord]] = defaultdict(list)
    for study, record in _record_paths(roots):
        if label(record.platform) == platform and record.config.get("dataset") in worlds:
            tied = record.config.get("pretrain.seed") == record.seed  # the presets tie the two: not a factor
            factors = tuple(
                v for k, v in zip(FACTORS, record.factors(), strict=True) if not (tied and k == "pretrain.seed")
            )
            groups[(study, factors)].append(record)
    finals, aucs = [], []
    for jobs in groups.values():
        if len({j.seed for j in jobs}) < 2:
            continue
        lo = max(j.curve("miou")[0][0] for j in jobs)
        hi = min(j.curve("miou")[0][-1] for j in jobs)
        finals.append(statistics.stdev(j.curve("miou")[1][-1] for j in jobs))
        aucs.append(statistics.stdev(_auc(j, lo, hi) for j in jobs))
    return {
        "configs": len(finals),
        "final_miou_sd": statistics.fmean(finals) if finals else math.nan,
        "auc_miou_sd": statistics.fmean(aucs) if aucs else math.nan,
    }


def summary(rows: list[dict], roots: Sequence[Path]) -> dict:
    """Mean and 95 % interval of the new-minus-old differences and of their absolute values."""
    out: dict = {"pairs": len(rows)}
    for key in ("start_miou", "final_miou", "auc_miou"):
        diffs = [r[key][1] - r[key][0] for r in rows]
        out[key] = {
            "difference": t_interval(diffs).to_dict(),
            "absolute": t_interval([abs(d) for d in diffs]).to_dict(),
        }
    # The pairs of one seed share their two pre-trained networks: they are not independent draws, so the
    # differences are also given per seed (its mean), and their interval over seeds.
    per_seed: dict[str, dict] = {}
    for seed in sorted({(r["config"]["dataset"], r["config"]["seed"]) for r in rows}, key=str):
        mine = [r for r in rows if (r["config"]["dataset"], r["config"]["seed"]) == seed]
        per_seed[f"{seed[0]} s{seed[1]}"] = {
            "pairs": len(mine),
            "start_miou": mine[0]["start_miou"],
            **{k: statistics.fmean(r[k][1] - r[k][0] for r in mine) for k in ("final_miou", "auc_miou")},
        }
    out["per_seed"] = per_seed
    for key in ("final_miou", "auc_miou"):
        out[key]["over_seeds"] = t_interval([s[key] for s in per_seed.values()]).to_dict()
    if rows:
        worlds = {r["config"]["dataset"] for r in rows}
        out["old_platform_seed_spread"] = {
            "worlds": sorted(worlds),
            **seed_spread(roots, rows[0]["platforms"][0], worlds),
        }
    return out


def markdown(rows: list[dict], stats: dict) -> str:
    lines = [
        "| job | iteration 0 (old → new) | final mIoU (old → new) | AUC mIoU (old → new) | Δ final | Δ AUC |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        s, f, a = r["start_miou"], r["final_miou"], r["auc_miou"]
        lines.append(
            f"| {r['job']} | {s[0]:.4f} → {s[1]:.4f} | {f[0]:.4f} → {f[1]:.4f} | {a[0]:.4f} → {a[1]:.4f} | "
            f"{f[1] - f[0]:+.4f} | {a[1] - a[0]:+.4f} |"
        )
    lines.append("")
    if rows:
        lines.append(f"Old: {rows[0]['platforms'][0]}; new: {rows[0]['platforms'][1]}.")
    for key, name in (("final_miou", "final mIoU"), ("auc_miou", "AUC mIoU")):
        d, a, seeds = stats[key]["difference"], stats[key]["absolute"], stats[key]["over_seeds"]
        # The interval is over seeds only: the pairs of one seed share its two pre-trained networks.
        interval = "" if seeds["n"] < 2 else f" [{seeds['ci95'][0]:+.4f}, {seeds['ci95'][1]:+.4f}]"
        lines.append(
            f"- {name}: new − old {seeds['mean']:+.4f}{interval} over {seeds['n']} seeds (the mean of each "
            f"seed's pairs); over the {d['n']} pairs, which are not independent, mean {d['mean']:+.4f}, "
            f"|new − old| {a['mean']:.4f}"
        )
    for name, s in stats.get("per_seed", {}).items():
        lines.append(
            f"- {name}: {s['pairs']} pairs, pre-trained {s['start_miou'][0]:.4f} → {s['start_miou'][1]:.4f}, "
            f"mean Δ final {s['final_miou']:+.4f}, mean Δ AUC {s['auc_miou']:+.4f}"
        )
    spread = stats.get("old_platform_seed_spread")
    if spread:
        lines.append(
            f"- seed spread on the old platform ({', '.join(spread['worlds'])}: {spread['configs']} configs with >= 2 "
            "seeds): SD of final mIoU "
            f"{spread['final_miou_sd']:.4f}, of AUC {spread['auc_miou_sd']:.4f}"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--records", type=Path, nargs="+", default=[Path("docs/studies"), SUPERSEDED], help="record roots"
    )
    parser.add_argument("--json", type=Path, default=None, help="also write the comparisons here")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    found = comparisons(replicates(args.records), args.records)
    for comparison in found:
        old, new = comparison["platforms"]
        logger.info("## %s → %s\n\n%s", old, new, markdown(comparison["rows"], comparison["summary"]))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"comparisons": found}, indent=2, sort_keys=True) + "\n")
    return 0


def comparisons(rows: list[dict], roots: Sequence[Path]) -> list[dict]:
    """The rows grouped by their (old, new) platforms, each with its :func:`summary`, the largest first."""
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for row in rows:
        groups[(row["platforms"][0], row["platforms"][1])].append(row)
    ordered = sorted(groups.items(), key=lambda g: (-len(g[1]), g[0]))
    return [{"platforms": list(pair), "rows": mine, "summary": summary(mine, roots)} for pair, mine in ordered]


if __name__ == "__main__":
    sys.exit(main())
