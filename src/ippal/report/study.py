"""Study reports: groups of jobs compared with intervals over seeds, built from job records only.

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

Writes ``report.md``, ``report.png`` and ``report.json`` into the study folder, offline.

**Pixel cost** (``--cost pixels``; the sweep report with ``evaluation.cost_axis: pixels``): the same
report with labelled (human) pixels in place of labelled images, written as ``report_pixels.md``,
``.png`` and ``.json``: the AUC over one labelled-pixel range common to the jobs that recorded their
pixel cost, *pixels to reach* the reference's final mIoU at measured points only, the curves against
labelled pixels. Jobs whose records hold no pixel cost (run before label costs were recorded) are *not
recorded* there: left out of the AUC, the pixels to reach and the curves (their final mIoU still
counts), never given an invented value; a group with no such job says "not recorded".

    python -m ippal.report.study --collect sweeps/study_planners docs/studies/study_planners
    python -m ippal.report.study docs/studies/study_planners        # the report from the records only
    python -m ippal.report.study --all docs/studies                 # every study report, docs/findings.md and
                                                                    # the study tables in docs/*.md (report.embed)
    python -m ippal.report.study docs/studies/study_x --cost pixels  # report_pixels.md: cost in labelled pixels
"""

from __future__ import annotations

import argparse
import itertools
import logging
import math
import re
import statistics
import sys
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ippal.core.atomic import atomic_write_bytes, atomic_write_text
from ippal.core.errors import DataError, IppalError
from ippal.core.jsonio import write_json
from ippal.core.logs import configure_logging
from ippal.report.curves import PANELS, curve_figure_png, images_to_reach, mean_level
from ippal.report.records import COSTS, FACTORS, IDENTITY, NAMED_ONLY_WHEN_SET, JobRecord, collect, load_records
from ippal.report.stats import Interval, paired_difference, t_interval

logger = logging.getLogger("ippal.report.study")  # not __name__: run as __main__, it would not be under "ippal"

FALLBACKS = {key: fallback for key, _, fallback in IDENTITY}
"""The value an older record takes for each identity key it lacks."""

CURVE_KEYS = tuple(key for key, _ in PANELS)

REPORT_STEM = {"images": "report", "pixels": "report_pixels"}
"""The report files of each label cost (``<stem>.md``, ``.png``, ``.json``)."""

UNIT = {"images": "images", "pixels": "pixels"}
"""A label cost's unit in the report's words and keys (``mean_images``, ``mean_pixels``)."""

COST_TITLE = {"images": "", "pixels": ", cost in labelled pixels"}
"""What a report's default title adds for its label cost."""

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
    pairs counted and those whose mIoU fell by more than ``threshold``."""
    pairs = losing = 0
    for record in records:
        miou = record.curve("miou")[1]
        for before, after in itertools.pairwise(miou[1:]):
            if math.isfinite(before) and math.isfinite(after):
                pairs += 1
                losing += after < before - threshold
    return {"threshold": threshold, "pairs": pairs, "losing": losing}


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


# --------------------------------------------------------------------------- rendering
def _diff_text(versus: dict[str, Any] | None, key: str) -> str:
    if not versus:
        return "—"
    d = Interval(**{k: versus[key][k] for k in ("mean", "half", "std", "n")})
    apart = versus.get("other_platform_seeds")
    seeds = ", ".join(map(str, apart or []))
    unpaired = f"; seed{'' if len(apart or []) == 1 else 's'} {seeds} not paired: other platforms" if apart else ""
    if d.n == 0:
        return "no pairs" + (f" ({unpaired[2:]})" if unpaired else "")
    return f"{d.mean:+.3f}" + (f" ± {d.half:.3f}" if math.isfinite(d.half) else "") + f" (n={d.n}{unpaired})"


def _interval_text(data: dict[str, Any], unrecorded: bool = False) -> str:
    """The interval's text; "not recorded" for none where ``unrecorded`` (the group's jobs lack the cost)."""
    if unrecorded and data["n"] == 0:
        return NOT_RECORDED
    return Interval(**{k: data[k] for k in ("mean", "half", "std", "n")}).text()


def _reach_text(reach: dict[str, Any] | None, cost: str = "images") -> str:
    if reach is None:
        return "n/a (no reference run)"
    missing = len(reach.get("not_recorded_seeds", []))
    if reach["of"] == 0 and missing:
        return NOT_RECORDED
    note = f"; {missing} not recorded" if missing else ""
    mean = reach[f"mean_{UNIT[cost]}"]
    if mean is None:
        return f"not reached (0/{reach['of']}, ≥ {reach['target_miou']:.3f}{note})"
    return f"{mean:.0f} ({reach['reached']}/{reach['of']} seeds, ≥ {reach['target_miou']:.3f}{note})"


def duration_text(seconds: float) -> str:
    """``12.5 min`` below an hour, ``1.7 h`` from one hour."""
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.1f} min"


def table_lines(summary: dict[str, Any]) -> list[str]:
    """The report's main table with the paragraph that says how it was measured (Markdown lines): one row
    per group, best AUC first; also embedded in hand-written pages (:mod:`ippal.report.embed`)."""
    span, ref, ctl = summary["common_range"], summary["reference"], summary["control"]
    cost = summary.get("cost", "images")
    unit, pixels = UNIT[cost], cost != "images"
    lines: list[str] = []
    if span:
        range_text = f"{span[0]:.0f} to {span[1]:.0f} {unit}"
    else:  # the image report keeps the wording of the reports committed before pixel costs
        range_text = "none (no common range)" if pixels else "none (no common range) images"
    if pixels:
        missing = summary.get("not_recorded", [])
        lines += [
            "Label cost in labelled pixels: pixels a person (or the oracle) labelled; pseudo labels are not "
            "counted. "
            + (
                f"{len(missing)} of {summary['jobs']} jobs did not record their pixel cost (run before label costs "
                "were recorded): they are left out of the AUC, the pixels to reach and the curves (their final "
                "mIoU counts) and show as not recorded."
                if missing
                else "Every job recorded it."
            ),
            "",
        ]
        measured = "labelled-pixel range every job that recorded it measured"
        first = "Pixels to reach"
    else:
        measured, first = "labelled-image range every job measured", "Images to reach"
    lines += [
        "Mean over seeds ± the half width of the 95 % Student-t interval (sample std, ddof = 1). "
        f"AUC: the mean mIoU level over the {measured} ({range_text}), "
        f"the same range for every group. {first}: the first measured point after the pre-trained "
        f"network's at or above {ref}'s final mIoU (mean over the seeds that reach it). Δ: paired per-seed "
        f"differences against {ref} (same acquisition where it ran, else its only run) and against the "
        f"`{ctl}` acquisition of the same planner, with the number of pairs n.",
        "",
        f"| group | seeds | AUC mIoU | final mIoU | labelled {unit} (final) | {unit} to reach {ref}'s final "
        f"| Δ AUC vs {ref} | Δ final vs {ref} | Δ AUC vs {ctl} |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    ordered = sorted(summary["groups"].items(), key=lambda kv: -_sort_key(kv[1]["auc_miou"]["mean"]))
    for name, g in ordered:
        final_cost = NOT_RECORDED if g["final_labelled"] is None else f"{g['final_labelled']:.0f}"
        seeds, missing = len(g["seeds"]), len(g.get("not_recorded_seeds", []))
        seeds_text = f"{seeds} ({seeds - missing} with pixel cost)" if missing else f"{seeds}"
        lines.append(
            f"| {name} | {seeds_text} | {_interval_text(g['auc_miou'], pixels)} | "
            f"{_interval_text(g['final_miou'])} | {final_cost} | {_reach_text(g['to_reach'], cost)} | "
            f"{_diff_text(g['vs_reference'], 'auc_miou')} | "
            f"{_diff_text(g['vs_reference'], 'final_miou')} | {_diff_text(g['vs_control'], 'auc_miou')} |"
        )
    return lines


def markdown(summary: dict[str, Any], title: str) -> str:
    """``report.md`` (``report_pixels.md``): how it was measured, the table, signal metrics, and the curves
    per iteration."""
    sec = summary["seconds"]
    cost = summary.get("cost", "images")
    unit, x_key, pixels = UNIT[cost], COSTS[cost], cost != "images"
    lines = [f"# {title}", ""]
    varying = ", ".join(f"{k} ({', '.join(map(str, v))})" for k, v in summary["varying"].items())
    constant = ", ".join(f"{k} = {v}" for k, v in summary["constant"].items())
    lines += [
        f"{summary['jobs']} jobs, seeds {', '.join(map(str, summary['seeds']))}. Groups differ in: {varying}.",
        f"The same in every job: {constant}." if constant else "",
        "",
    ]
    if sec["jobs_total"] is not None:
        shared = (
            f"; shared stages (data set, pre-training) {duration_text(sec['shared_total'])} more, counted once"
            if sec["shared_total"]
            else ""
        )
        reused = (
            f" {sec['jobs_reused']} of the jobs were copied from identical jobs of another study (their time is"
            " that run's)."
            if sec.get("jobs_reused")
            else ""
        )
        threads = sec.get("threads") or {}
        threads_text = (
            " Torch threads per job (CPU results repeat bit for bit only at the same count): "
            + ", ".join(f"{k} ({v} job{'' if v == 1 else 's'})" for k, v in threads.items())
            + ". Job time is each job's own wall-clock time, summed: jobs that ran side by side (a parallel "
            "launcher, fewer threads each) overlap, so the study took less than that."
            if threads
            else ""
        )
        platforms = sec.get("platforms") or {}
        if platforms:
            threads_text += (
                " Computed on: "
                + "; ".join(f"{k} ({v} job{'' if v == 1 else 's'})" for k, v in platforms.items())
                + (" (jobs of different platforms are never paired)." if len(platforms) > 1 else ".")
            )
        lines += [
            f"Time: {duration_text(sec['jobs_total'])} of job time in all ({sec['jobs_timed']} timed jobs, median "
            f"{duration_text(sec['job_median'])} per job{shared}).{reused}{threads_text}",
            "",
        ]
    else:
        lines += ["Time: not recorded in these job records.", ""]
    lines += table_lines(summary)
    losses = summary.get("retrain_losses")
    if losses and losses["pairs"]:
        lines += [
            "",
            f"Re-training on a superset (iteration i to i + 1, from the first re-trained model on, every job) "
            f"lost more than {losses['threshold']:g} test mIoU in {losses['losing']} of {losses['pairs']} pairs "
            f"({losses['losing'] / losses['pairs']:.0%}).",
        ]
    ordered = sorted(summary["groups"].items(), key=lambda kv: -_sort_key(kv[1]["auc_miou"]["mean"]))
    signal_keys = sorted({k for g in summary["groups"].values() for k in g["signals"]})
    if signal_keys:
        lines += [
            "",
            "Signal metrics (mean over iterations per seed, then over seeds ± 95 % interval):",
            "",
            "| group | " + " | ".join(signal_keys) + " |",
            "|---|" + "---|" * len(signal_keys),
        ]
        for name, g in ordered:
            cells = [_interval_text(g["signals"][k]) if k in g["signals"] else "—" for k in signal_keys]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    over = "mean over the seeds that recorded it" if pixels else "mean over seeds"
    lines += [
        "",
        f"![curves]({REPORT_STEM[cost]}.png)",
        "",
        f"Per iteration ({over}: labelled {unit} → mIoU):",
        "",
    ]
    for name, g in sorted(summary["groups"].items()):
        text = ", ".join(f"{r[x_key]:.0f} → {r['miou']:.3f}" for r in g["mean"])
        lines.append(f"- **{name}**: " + (text if text or not pixels else NOT_RECORDED))
    for key in signal_keys:
        lines += ["", f"Per iteration ({over}: labelled {unit} → {key}):", ""]
        for name, g in sorted(summary["groups"].items()):
            if key in g["signals"]:
                points = [(r[x_key], r.get(key)) for r in g["mean"]]
                text = ", ".join(f"{x:.0f} → {v:.3f}" for x, v in points if v is not None and math.isfinite(v))
                lines.append(f"- **{name}**: {text if text or not pixels else NOT_RECORDED}")
    out: list[str] = []
    for line in lines:  # no two blank lines in a row (the constant line may be empty)
        if line or (out and out[-1]):
            out.append(line)
    return "\n".join(out) + "\n"


def _sort_key(value: float) -> float:
    return value if math.isfinite(value) else -math.inf


def write_study_report(
    records: Sequence[JobRecord],
    folder: Path,
    title: str,
    reference: str = "coverage",
    control: str = "random",
    cost: str = "images",
) -> dict[str, Any]:
    """Write ``report.md``, ``report.png`` and ``report.json`` of ``records`` into ``folder`` (for
    ``cost="pixels"``: ``report_pixels.*``, curves against labelled pixels); the summary."""
    if not records:
        raise DataError(folder, "no job records to report on")
    summary = summarise(records, reference, control, cost)
    summary["title"] = title
    groups = {n: g for n, g in summary["groups"].items() if g["mean"]}  # a group without the cost: no curve
    span = tuple(summary["common_range"]) if summary["common_range"] else None
    png = curve_figure_png(
        {n: g["mean"] for n, g in groups.items()},
        f"{title}\nmean over seeds, bands: 95 % t-interval",
        {n: g["ci95_half"] for n, g in groups.items()},
        span,
        x_key=COSTS[cost],
    )
    stem = REPORT_STEM[cost]
    atomic_write_bytes(folder / f"{stem}.png", png)
    atomic_write_text(folder / f"{stem}.md", markdown(summary, title))
    write_json(folder / f"{stem}.json", summary)
    logger.info("report: %s", folder / f"{stem}.md")
    return summary


def build(
    study_dir: Path,
    title: str | None = None,
    reference: str = "coverage",
    control: str = "random",
    cost: str = "images",
) -> dict:
    """The report of ``study_dir`` from its committed job records (``study_dir/jobs/*.json``) only (the
    pixel-cost variant for ``cost="pixels"``)."""
    study_dir = Path(study_dir)
    records = load_records(study_dir)
    title = title or f"Study report: {study_dir.name} ({len(records)} jobs)" + COST_TITLE[cost]
    return write_study_report(records, study_dir, title, reference, control, cost)


def log_report(uri: str, experiment: str, folder: Path, summary: dict[str, Any], create: bool = False) -> None:
    """Log the report's files and each group's scores to MLflow as a ``report`` run of ``experiment``
    (created when ``create``, with its artifacts in ``mlartifacts/`` beside a SQLite database; otherwise
    nothing is logged where it does not exist). A pixel-cost report is a run ``report_pixels-<folder>``
    with ``<group>/auc_miou_pixels`` and ``<group>/d_auc_pixels_vs_reference``."""
    from ippal.tracking.store import ensure_experiment, open_client, sqlite_path

    client = open_client(uri, "tracking.uri")
    found = client.get_experiment_by_name(experiment)
    if found is None and not create:
        return
    if found is None:
        database = sqlite_path(uri)  # artifacts beside a SQLite database, as the sweeps keep them
        artifacts = (Path(database).parent / "mlartifacts").resolve().as_uri() if database else None
        experiment_id = ensure_experiment(client, experiment, artifacts)
    else:
        experiment_id = found.experiment_id
    cost = summary.get("cost", "images")
    stem, suffix = REPORT_STEM[cost], "" if cost == "images" else f"_{cost}"
    run = client.create_run(experiment_id, run_name=f"{stem}-{folder.name}", tags={"ippal.step": "report"})
    for name, g in summary["groups"].items():
        key = re.sub(r"[^0-9A-Za-z_.\-/ ]", "-", name.replace(" / ", "_").replace(" ", ""))
        values = {
            f"auc_miou{suffix}": g["auc_miou"]["mean"],
            "final_miou": g["final_miou"]["mean"],
            f"d_auc{suffix}_vs_reference": (g["vs_reference"] or {}).get("auc_miou", {}).get("mean", math.nan),
        }
        for metric, value in values.items():
            if value is not None and math.isfinite(value):
                client.log_metric(run.info.run_id, f"{key}/{metric}", value)
    for name in (f"{stem}.md", f"{stem}.png", f"{stem}.json"):
        client.log_artifact(run.info.run_id, str(folder / name))
    client.set_terminated(run.info.run_id, "FINISHED")


def study_dirs(root: Path) -> list[Path]:
    """The study folders under ``root``: those holding a ``jobs/`` folder."""
    return sorted(p.parent for p in Path(root).glob("*/jobs") if p.is_dir())


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Study reports from committed job records (docs/studies/<study>).")
    parser.add_argument("study_dir", nargs="?", help="a study folder with jobs/*.json; its report is rebuilt")
    parser.add_argument("--collect", nargs=2, metavar=("SWEEP_DIR", "DEST"), help="copy the finished jobs' records")
    parser.add_argument(
        "--all",
        metavar="ROOT",
        help="rebuild the report of every study folder under ROOT, then the findings page and the generated study "
        "tables of the pages beside ROOT (ippal.report.embed)",
    )
    parser.add_argument(
        "--findings", default=None, help="with --all: the claims page (default findings.md beside ROOT; + .json)"
    )
    parser.add_argument("--title", default=None)
    parser.add_argument("--reference", default="coverage", help="planner of the paired differences (default coverage)")
    parser.add_argument("--control", default="random", help="acquisition control of the same planner (default random)")
    parser.add_argument(
        "--cost",
        choices=list(COSTS),
        default="images",
        help="label cost of the report: images (report.md, default) or pixels (report_pixels.md: AUC and pixels to "
        "reach over labelled pixels; the findings page of --all stays image-based)",
    )
    parser.add_argument("--tracking-uri", default=None, help="also log each report to this MLflow tracking URI")
    parser.add_argument("--experiment", default=None, help="MLflow experiment (default: the study folder's name)")
    args = parser.parse_args(argv)
    configure_logging()
    try:
        if sum(x is not None for x in (args.study_dir, args.collect, args.all)) != 1:
            parser.error("give one of: STUDY_DIR, --collect SWEEP_DIR DEST, --all ROOT")
        if args.collect:
            collect(Path(args.collect[0]), Path(args.collect[1]))
            folders = [Path(args.collect[1])]
        elif args.all:
            folders = study_dirs(Path(args.all))
            if not folders:
                logger.warning("%s: no study folder (one with jobs/*.json): only the findings page", args.all)
        else:
            folders = [Path(args.study_dir)]
        for folder in folders:
            summary = build(folder, args.title if len(folders) == 1 else None, args.reference, args.control, args.cost)
            if args.tracking_uri:
                log_report(args.tracking_uri, args.experiment or folder.name, folder, summary, create=True)
        if args.all:
            from ippal.report.findings import write_findings  # it imports this module

            write_findings(Path(args.all), Path(args.findings) if args.findings else None)
            from ippal.report.embed import refresh_pages  # it imports this module

            refresh_pages(Path(args.all))
    except IppalError as exc:
        logger.error("%s", exc)
        sys.exit(2)


if __name__ == "__main__":
    main()
