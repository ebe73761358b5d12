"""The Markdown of a study report (``report.md``; ``report_pixels.md`` for the pixel cost) from the summary
of :func:`ippal.report.comparison.summarise`: how it was measured, the main table (also embedded in
hand-written pages, :mod:`ippal.report.embed`), the signal metrics and the curves per iteration."""

from __future__ import annotations

import math
from typing import Any

from ippal.report.comparison import NOT_RECORDED, UNIT
from ippal.report.records import COSTS
from ippal.report.stats import Interval

REPORT_STEM = {"images": "report", "pixels": "report_pixels"}
"""The report files of each label cost (``<stem>.md``, ``.png``, ``.json``)."""


def _diff_text(versus: dict[str, Any] | None, key: str) -> str:
    if not versus:
        return "—"
    d = Interval.from_dict(versus[key])
    apart = versus.get("other_platform_seeds")
    seeds = ", ".join(map(str, apart or []))
    unpaired = f"; seed{'' if len(apart or []) == 1 else 's'} {seeds} not paired: other platforms" if apart else ""
    if d.n == 0:
        return "no pairs" + (f" ({unpaired[2:]})" if unpaired else "")
    return f"{d.mean:+.3f}" + (f" ± {d.half:.3f}" if math.isfinite(d.half) else "") + f" (n={d.n}{unpaired})"


def _loss_classes_text(losses: dict[str, Any]) -> str:
    """The sentence giving each class's mean share of such a loss (``clutter 51%, tree 20%, ...``); "" when
    no losing pair has per-class IoUs."""
    shares = losses.get("class_share") or {}
    if not shares:
        return ""
    parts = ", ".join(f"{name} {round(share, 2) + 0.0:.0%}" for name, share in shares.items())  # no "-0%"
    return f" Per class, the mean share of such a loss ({losses['class_pairs']} pairs with per-class IoUs): {parts}."


def _interval_text(data: dict[str, Any], unrecorded: bool = False) -> str:
    """The interval's text; "not recorded" for none where ``unrecorded`` (the group's jobs lack the cost)."""
    if unrecorded and data["n"] == 0:
        return NOT_RECORDED
    return Interval.from_dict(data).text()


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
            f"({losses['losing'] / losses['pairs']:.0%}).{_loss_classes_text(losses)}",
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
