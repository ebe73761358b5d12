"""The statistics of a study report: groups of jobs compared with intervals over seeds, from job records only.

A *group* is the jobs that differ only in the seed; groups differ in the config factors that vary in
the study (planner x acquisition x ...; :data:`ippal.report.records.FACTORS`). Per group, over its
seeds (mean and 95 % Student-t interval, ``ddof=1``; :mod:`ippal.report.stats`):

* **AUC mIoU**: the mean level of the mIoU curve over ONE labelled-image range common to every job of
  the study (the intersection of their measured ranges; trapezoids on measured points, interpolated
  only between measured points, never extrapolated);
* **final mIoU** and the labelled images at the end;
* **images to reach** the reference's final mIoU: the first *measured* point after the 0-image point
  at or above it, per seed, with how many seeds reached it (never interpolated);
* **paired differences** seed by seed against the reference planner's group (default ``coverage``; the
  one with the same acquisition, else the reference planner's only run, so coverage, whose path
  ignores the acquisition, serves every acquisition) and against the ``random`` acquisition control of
  the same planner, with the number of pairs;
* the mean of signal metrics (evaluation row keys ``signal_*`` or ``*auroc*``) where jobs record them;
* the study's job time (the sum, and the median per job).

**Pixel cost** (``cost="pixels"``): the same statistics with labelled (human) pixels in place of
labelled images: the AUC over one labelled-pixel range common to the jobs that recorded their
pixel cost, *pixels to reach* the reference's final mIoU at measured points only, the curves against
labelled pixels. Jobs whose records hold no pixel cost (run before label costs were recorded) are *not
recorded* there: left out of the AUC, the pixels to reach and the curves (their final mIoU still
counts), never given an invented value; a group with no such job says "not recorded".

:func:`summarise` gives the summary (a study's ``report.json``); :mod:`ippal.report.study_text` writes its
Markdown and :mod:`ippal.report.study` the report's files.
"""

from __future__ import annotations

import itertools
import math
import statistics
from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ippal.core.errors import DataError
from ippal.report.curves import PANELS, images_to_reach, mean_level
from ippal.report.records import COSTS, FACTORS, IDENTITY, NAMED_ONLY_WHEN_SET, JobRecord, as_number
from ippal.report.stats import paired_difference, t_interval

FALLBACKS = {key: fallback for key, _, fallback in IDENTITY}
"""The value an older record takes for each identity key it lacks."""

CURVE_KEYS = tuple(key for key, _ in PANELS)

UNIT = {"images": "images", "pixels": "pixels"}
"""A label cost's unit in the report's words and keys (``mean_images``, ``mean_pixels``)."""

NOT_RECORDED = "not recorded"


def signal_values(row: dict[str, Any]) -> dict[str, float]:
    """The signal metrics of an evaluation row: numeric ``signal_*`` / ``*auroc*`` keys, and the entries of
    a ``signal`` mapping as ``signal_<key>``."""
    out = {}
    for key, value in row.items():
        if isinstance(value, dict) and key == "signal":
            out.update({f"signal_{k}": float(v) for k, v in value.items() if _is_number(v)})
        elif (key.startswith("signal_") or "auroc" in key) and _is_number(value):
            out[key] = float(value)
    return out


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def common_range(records: Sequence[JobRecord], cost: str = "images") -> tuple[float, float] | None:
    """The range of the label cost ``cost`` (labelled images, or human pixels) every job measured: (largest
    first point, smallest last point); None if empty or a job did not record that cost."""
    curves = [r.curve("miou", cost)[0] for r in records]
    if not curves or not all(math.isfinite(v) for x in curves for v in (x[0], x[-1])):
        return None
    lo = max(x[0] for x in curves)
    hi = min(x[-1] for x in curves)
    return (lo, hi) if hi >= lo else None


def varying_factors(records: Sequence[JobRecord]) -> dict[str, list[Any]]:
    """Factor -> its values, for the factors with more than one value in the study (planner and
    acquisition always listed)."""
    out = {}
    for i, key in enumerate(FACTORS):
        values = sorted({r.factors()[i] for r in records}, key=str)
        if len(values) > 1 or key in ("planner", "acquisition"):
            out[key] = values
    return out


def group_label(config: dict[str, Any], varying: Sequence[str]) -> str:
    """``planner / acquisition`` and the other varying factors (``dubai``, ``init=random``, ``start=...``)."""
    parts = [str(config["planner"]), str(config["acquisition"])]
    for key in varying:
        if key in ("planner", "acquisition"):
            continue
        value = config.get(key)
        if key == "dataset":
            parts.append(str(value))
        elif key == "pretrain.enabled":
            parts.append("init=" + ("pretrained" if value else "random"))
        else:
            text = "x".join(str(v) for v in value) if isinstance(value, (list, tuple)) else str(value)
            parts.append(f"{key.rsplit('.', 1)[-1]}={text}")
    return " / ".join(parts)


def summarise(
    records: Sequence[JobRecord], reference: str = "coverage", control: str = "random", cost: str = "images"
) -> dict[str, Any]:
    """The study's statistics (the content of ``report.json``, ``report_pixels.json`` for ``cost="pixels"``);
    see the module docstring."""
    if cost not in COSTS:
        raise ValueError(f"cost {cost!r}: expected one of {list(COSTS)}")
    if not records:
        return {"jobs": 0, "groups": {}}
    varying = varying_factors(records)
    members: dict[tuple, list[JobRecord]] = defaultdict(list)
    for record in records:
        members[record.factors()].append(record)
    recorded = [r for r in records if r.cost_recorded(cost)]
    span = common_range(recorded, cost)
    groups: dict[str, dict[str, Any]] = {}
    configs: dict[str, dict[str, Any]] = {}
    jobs_of: dict[str, list[JobRecord]] = {}
    for jobs in members.values():
        jobs.sort(key=lambda r: r.seed)
        seeds = [r.seed for r in jobs]
        if len(set(seeds)) != len(seeds):
            names = ", ".join(r.name for r in jobs)
            raise DataError(names, f"two jobs of one group have the same seed ({seeds}): collect each job once")
        label = group_label(jobs[0].config, list(varying))
        configs[label] = {k: jobs[0].config.get(k) for k in FACTORS}
        jobs_of[label] = jobs
        groups[label] = _group(jobs, span, cost)
    for label, g in groups.items():
        g["config"] = configs[label]
        ref = _reference_of(label, configs, reference)
        mine = jobs_of[label]
        paired_ref = ref is not None and ref != label
        g["vs_reference"] = _versus(g, groups[ref], ref, mine, jobs_of[ref]) if paired_ref else None
        g["to_reach"] = _to_reach(jobs_of[label], groups[ref], ref, cost) if ref else None
        ctl = _control_of(label, configs, control)
        g["vs_control"] = _versus(g, groups[ctl], ctl, mine, jobs_of[ctl]) if ctl is not None else None
    out = {
        "jobs": len(records),
        "seeds": sorted({r.seed for r in records}),
        "varying": {k: list(v) for k, v in varying.items()},
        "constant": {
            k: records[0].config.get(k)
            for k in FACTORS
            if k not in varying and not (k in NAMED_ONLY_WHEN_SET and records[0].config.get(k) == FALLBACKS[k])
        },
        "common_range": list(span) if span else None,
        "reference": reference,
        "control": control,
        "seconds": job_seconds(records),
        "retrain_losses": retrain_losses(records),
        "groups": dict(sorted(groups.items())),
    }
    if cost != "images":  # the image report's keys stay those of the reports committed before pixel costs
        names = {r.name for r in recorded}
        out.update({"cost": cost, "not_recorded": sorted(r.name for r in records if r.name not in names)})
    return out


def _group(jobs: list[JobRecord], span: tuple[float, float] | None, cost: str = "images") -> dict[str, Any]:
    """One group's statistics; the AUC, the curves and the final cost over the jobs that recorded ``cost``."""
    measured = [r for r in jobs if r.cost_recorded(cost)]
    unit = f"labelled {UNIT[cost]}"
    auc = {r.seed: mean_level(*r.curve("miou", cost), *span, unit=unit) if span else math.nan for r in measured}
    final = {r.seed: r.curve("miou")[1][-1] for r in jobs}
    n = min((len(r.rows) for r in measured), default=0)
    mean_rows, half_rows = [], []
    signal_keys = sorted({k for r in jobs for row in r.rows for k in signal_values(row)})
    for k in range(n):
        intervals = {"labelled_images": t_interval([r.rows[k]["labelled_images"] for r in measured])}
        if cost != "images":
            intervals[COSTS[cost]] = t_interval([r.curve("miou", cost)[0][k] for r in measured])
        intervals.update({key: t_interval([r.curve(key)[1][k] for r in measured]) for key in CURVE_KEYS})
        intervals.update(
            {key: t_interval([signal_values(r.rows[k]).get(key, math.nan) for r in measured]) for key in signal_keys}
        )
        mean_rows.append({key: i.mean for key, i in intervals.items()})
        half_rows.append({key: i.half for key, i in intervals.items()})
    signals = {}
    for key in signal_keys:
        per_seed = [np.nanmean([signal_values(row).get(key, math.nan) for row in r.rows] or [math.nan]) for r in jobs]
        signals[key] = t_interval([float(v) for v in per_seed]).to_dict()
    out = {
        "seeds": [r.seed for r in jobs],
        "jobs": [r.name for r in jobs],
        "auc_miou": t_interval(list(auc.values())).to_dict(),
        "auc_miou_per_seed": auc,
        "final_miou": t_interval(list(final.values())).to_dict(),
        "final_miou_per_seed": final,
        "final_labelled": float(np.mean([r.curve("miou", cost)[0][-1] for r in measured])) if measured else None,
        "signals": signals,
        "mean": mean_rows,
        "ci95_half": half_rows,
    }
    if cost != "images":
        out["not_recorded_seeds"] = [r.seed for r in jobs if r not in measured]
    return out


def _others(config: dict[str, Any], skip: tuple[str, ...]) -> tuple:
    return tuple(str(config.get(k)) for k in FACTORS if k not in skip)


def _reference_of(label: str, configs: dict[str, dict[str, Any]], planner: str) -> str | None:
    """The reference planner's group for ``label``: same factors but planner and acquisition; the one with
    the same acquisition where it exists, else the first by acquisition name."""
    mine = configs[label]
    candidates = sorted(
        (c["acquisition"], name)
        for name, c in configs.items()
        if c["planner"] == planner
        and _others(c, ("planner", "acquisition")) == _others(mine, ("planner", "acquisition"))
    )
    same = [name for acquisition, name in candidates if acquisition == mine["acquisition"]]
    return same[0] if same else (candidates[0][1] if candidates else None)


def _control_of(label: str, configs: dict[str, dict[str, Any]], control: str) -> str | None:
    """The group of the same planner and factors with the ``control`` acquisition (None for the control itself)."""
    mine = configs[label]
    if mine["acquisition"] == control:
        return None
    for name, c in configs.items():
        if c["acquisition"] == control and _others(c, ("acquisition",)) == _others(mine, ("acquisition",)):
            return name
    return None


def _versus(
    group: dict[str, Any], other: dict[str, Any], name: str, jobs: list[JobRecord], other_jobs: list[JobRecord]
) -> dict[str, Any]:
    """The paired differences of ``group`` minus ``other`` over the seeds both computed on one platform
    (``jobs`` / ``other_jobs``: their records); seeds whose two jobs ran on different platforms are left
    out and listed under ``other_platform_seeds``."""
    made_on = {r.seed: r.platform_key for r in other_jobs}
    apart = sorted(r.seed for r in jobs if r.seed in made_on and made_on[r.seed] != r.platform_key)

    def per_seed(g: dict[str, Any], key: str) -> dict[int, float]:
        return {int(s): v for s, v in g[key].items() if v is not None and math.isfinite(v) and int(s) not in apart}

    out = {
        "group": name,
        "auc_miou": paired_difference(
            per_seed(group, "auc_miou_per_seed"), per_seed(other, "auc_miou_per_seed")
        ).to_dict(),
        "final_miou": paired_difference(
            per_seed(group, "final_miou_per_seed"), per_seed(other, "final_miou_per_seed")
        ).to_dict(),
    }
    if apart:
        out["other_platform_seeds"] = apart
    return out


def _to_reach(jobs: list[JobRecord], reference: dict[str, Any], name: str, cost: str = "images") -> dict[str, Any]:
    """The label cost at which each seed first reaches the reference's final mIoU (measured points only), over
    the seeds that recorded ``cost``; ``mean_<unit>`` / ``median_<unit>`` over the seeds that reach it."""
    target = reference["final_miou"]["mean"]
    measured = [r for r in jobs if r.cost_recorded(cost)]
    per_seed = {r.seed: images_to_reach(*r.curve("miou", cost), target) for r in measured}
    hits = [v for v in per_seed.values() if v is not None]
    unit = UNIT[cost]
    out = {
        "reference": name,
        "target_miou": target,
        "per_seed": per_seed,
        "reached": len(hits),
        "of": len(per_seed),
        f"mean_{unit}": float(np.mean(hits)) if hits else None,
        f"median_{unit}": float(np.median(hits)) if hits else None,
    }
    if cost != "images":
        out["not_recorded_seeds"] = [r.seed for r in jobs if r not in measured]
    return out


RETRAIN_LOSS = 0.02
"""Issue 12's curve target: re-training on a superset should rarely lose more than this much test mIoU."""


def retrain_losses(records: Sequence[JobRecord], threshold: float = RETRAIN_LOSS) -> dict[str, Any]:
    """How often re-training on a superset lost test mIoU: over every job's consecutive iterations
    i -> i + 1 from the first re-trained model on (i >= 1; iteration 0 is the pre-trained network), the
    pairs counted and those whose mIoU fell by more than ``threshold``.

    ``class_share``: which classes such losses come from. Per losing pair whose two rows hold
    ``per_class_iou``, class c's share of the loss is (IoU_c(i) - IoU_c(i + 1)) / K / (mIoU(i) -
    mIoU(i + 1)), K the classes with an IoU at i (the mIoU is their mean, so the shares sum to 1; a class
    that gained has a negative share); the mean over those pairs (``class_pairs`` of them), largest first.
    """
    pairs = losing = 0
    shares: dict[str, list[float]] = defaultdict(list)
    for record in records:
        rows = record.rows[1:]
        for before, after in itertools.pairwise(rows):
            a, b = as_number(before.get("miou")), as_number(after.get("miou"))
            if not (math.isfinite(a) and math.isfinite(b)):
                continue
            pairs += 1
            if b >= a - threshold:
                continue
            losing += 1
            ious_a, ious_b = before.get("per_class_iou"), after.get("per_class_iou")
            if not (isinstance(ious_a, Mapping) and isinstance(ious_b, Mapping)):
                continue
            present = [c for c, v in ious_a.items() if math.isfinite(as_number(v))]
            for c in present:
                change = as_number(ious_a[c]) - as_number(ious_b.get(c))
                shares[c].append(change / len(present) / (a - b) if math.isfinite(change) else 0.0)
    class_pairs = max((len(v) for v in shares.values()), default=0)
    class_share = {c: float(np.mean(v)) for c, v in shares.items()}
    return {
        "threshold": threshold,
        "pairs": pairs,
        "losing": losing,
        "class_pairs": class_pairs,
        "class_share": dict(sorted(class_share.items(), key=lambda kv: -kv[1])),
    }


def job_seconds(records: Sequence[JobRecord]) -> dict[str, Any]:
    """Job time of ``records``: seconds in all and the median per timed job; shared stages counted once."""
    timed = [r.seconds for r in records if r.seconds is not None]
    shared: dict[str, float] = {}
    for r in records:
        shared.update(r.shared_seconds)
    return {
        "jobs_reused": sum(r.reused_from is not None for r in records),
        "jobs_timed": len(timed),
        "jobs_total": float(sum(timed)) if timed else None,
        "job_median": float(statistics.median(timed)) if timed else None,
        "shared_total": float(sum(v for v in shared.values() if math.isfinite(v))) if shared else None,
        "shared_stages": len(shared),
        "threads": thread_counts(records),
        "platforms": platform_counts(records),
    }


def platform_counts(records: Sequence[JobRecord]) -> dict[str, int]:
    """How many jobs were computed on each platform (:func:`ippal.config.platform.label` -> count, most first)."""
    from ippal.config.platform import label

    counts: dict[str, int] = defaultdict(int)
    for r in records:
        counts[label(r.platform)] += 1
    return dict(sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))


def thread_counts(records: Sequence[JobRecord]) -> dict[str, int]:
    """How many jobs ran with each torch thread count (``"2": 13``, ``"not recorded": 6``); empty where no
    record holds one."""
    if all(r.threads is None for r in records):
        return {}
    counts: dict[str, int] = defaultdict(int)
    for r in sorted(records, key=lambda r: -(r.threads or 0)):
        counts[NOT_RECORDED if r.threads is None else str(r.threads)] += 1
    return dict(counts)
