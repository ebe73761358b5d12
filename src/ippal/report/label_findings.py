"""Issue 13's targets per world, judged from the labelling study's committed records.

Source: ``docs/studies/study_labelling`` (``study_labelling_<world>`` for another world), the preset
``conf/experiment/study_labelling.yaml``: the planners CMA-ES and coverage, each with dense labels and
with the sparse annotators (``random``, ``uncertainty``, ``impurity``, ``superpixels``), these with and
without pseudo labels. Pairs: the same
seed, planner, world and every other identifying factor
(:func:`ippal.report.findings.pairs_of`).

* **T1, sparse + pseudo labels reach >= 95 % of dense with <= 1 % of its pixels.** Per planner and
  sparse annotator with pseudo labels, against dense labels: the ratio of final test mIoU per seed
  (mean and 95 % t-interval) and the ratio of final human pixels (its largest value over the seeds).
  *met* when the interval of the mIoU ratio lies at or above 0.95 and every seed used at most 1 % of
  the dense pixels; *not met* when the interval lies below 0.95 or a seed used more than 1 %;
  *inconclusive* otherwise (an interval across 0.95, fewer than 2 pairs); *not measured* without pairs.
* **T2, at equal human pixel cost uncertainty-chosen pixels beat random pixels.** Per planner, with and
  without pseudo labels: ``uncertainty`` minus ``random``, the paired difference of the mean mIoU level
  over the labelled-pixel range every job of the comparison measured (Δ AUC over pixels, primary) and of
  the final mIoU; the interval side as in the findings page (above / below / overlaps / too few).
  Both annotators label the same number of pixels per image, so equal cost holds image by image.

Controls beside the targets (they decide nothing): T1's ratio for the sparse annotators *without* pseudo
labels (``T1_reference``: what the sparse human labels alone reach), and what pseudo labels add to each
sparse annotator (``pseudo_labels``: with minus without, the same annotator, planner and seed; Δ AUC over
labelled pixels and Δ final mIoU), so that a T1 result can be traced to the human pixels or to the pseudo
labels.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from ippal.report.findings import Comparison, compare, pairs_of
from ippal.report.records import JobRecord
from ippal.report.stats import t_interval

STUDY = "study_labelling"
PRESETS = ("study_labelling",)
"""The presets whose sweeps (one folder, ``sweeps/study_labelling``) make the study."""
PLANNERS = ("cmaes", "coverage")
SPARSE = ("random", "uncertainty", "impurity", "superpixels")
MIOU_SHARE = 0.95
"""T1: the share of the dense-label final mIoU sparse + pseudo labels must reach."""
PIXEL_SHARE = 0.01
"""T1: the most human pixels sparse + pseudo labels may use, as a share of dense labels' pixels."""


def _final_pixels(record: JobRecord) -> float:
    x, _ = record.curve("miou", "pixels")
    return x[-1] if x else math.nan


def fraction_target(records: Sequence[JobRecord], planner: str, annotator: str, pseudo: bool = True) -> dict[str, Any]:
    """T1 for one planner and annotator (see the module docstring); ``pseudo`` false: the same measure for the
    annotator's jobs without pseudo labels (the reference rows)."""
    comparison = Comparison(
        f"{planner}: {annotator}{' + pseudo labels' if pseudo else ' alone'} vs dense",
        {"planner": planner, "annotator": annotator, "labelling.pseudo_labels": pseudo},
        {"planner": planner, "annotator": "dense", "labelling.pseudo_labels": False},
    )
    pairs = pairs_of(records, comparison)
    ratios = [t.curve("miou")[1][-1] / r.curve("miou")[1][-1] for t, r in pairs]
    shares = [_final_pixels(t) / _final_pixels(r) for t, r in pairs]
    ratio = t_interval(ratios).to_dict()
    share = max(shares) if shares and all(math.isfinite(s) for s in shares) else None
    lo, hi = ratio["ci95"]
    if not pairs:
        result = "not measured"
    elif (share is not None and share > PIXEL_SHARE) or (math.isfinite(hi) and hi < MIOU_SHARE):
        result = "not met"
    elif ratio["n"] >= 2 and math.isfinite(lo) and lo >= MIOU_SHARE and share is not None:
        result = "met"
    else:
        result = "inconclusive"
    return {
        "label": comparison.label,
        "seeds": [t.seed for t, _ in pairs],
        "jobs": [[t.name, r.name] for t, r in pairs],
        "miou_ratio": ratio,
        "pixel_share_max": share,
        "result": result,
    }


def uncertainty_target(records: Sequence[JobRecord], planner: str, pseudo: bool) -> dict[str, Any]:
    """T2 for one planner, with or without pseudo labels (see the module docstring): :func:`compare` over
    labelled pixels (``auc_miou`` and ``common_range`` in pixels)."""
    where = {"planner": planner, "labelling.pseudo_labels": pseudo}
    comparison = Comparison(
        f"{planner}{' + pseudo labels' if pseudo else ''}: uncertainty vs random pixels",
        {**where, "annotator": "uncertainty"},
        {**where, "annotator": "random"},
    )
    return compare(records, comparison, cost="pixels")


def pseudo_label_effect(records: Sequence[JobRecord], planner: str, annotator: str) -> dict[str, Any]:
    """What pseudo labels add to one sparse annotator (see the module docstring): :func:`compare` over labelled
    pixels, with minus without."""
    where = {"planner": planner, "annotator": annotator}
    comparison = Comparison(
        f"{planner}: {annotator}, with vs without pseudo labels",
        {**where, "labelling.pseudo_labels": True},
        {**where, "labelling.pseudo_labels": False},
    )
    return compare(records, comparison, cost="pixels")


def label_targets(records: Sequence[JobRecord]) -> dict[str, Any]:
    """Both targets and their controls over one world's labelling-study records (just the job count when there
    are none)."""
    if not records:
        return {"jobs": 0}
    return {
        "jobs": len(records),
        "T1": [fraction_target(records, p, a) for p in PLANNERS for a in SPARSE],
        "T1_reference": [fraction_target(records, p, a, pseudo=False) for p in PLANNERS for a in SPARSE],
        "T2": [uncertainty_target(records, p, pseudo) for p in PLANNERS for pseudo in (False, True)],
        "pseudo_labels": [pseudo_label_effect(records, p, a) for p in PLANNERS for a in SPARSE],
    }


def _interval(d: Mapping[str, Any], signed: bool = True) -> str:
    if d["n"] == 0:
        return "no pairs"
    fmt = "+.3f" if signed else ".3f"
    if d["n"] < 2 or not math.isfinite(d["half"]):
        return f"{d['mean']:{fmt}} (n=1, no interval)"
    lo, hi = d["ci95"]
    return f"{d['mean']:{fmt}} [{lo:{fmt}}, {hi:{fmt}}] (n={d['n']})"


def markdown_lines(world: str, targets: Mapping[str, Any]) -> list[str]:
    """The labelling section of one world on the findings page."""
    lines = [f"### Labelling ({world}): issue 13's targets, from {STUDY}", ""]
    if not targets["jobs"]:
        name = STUDY if world == "synthetic" else f"{STUDY}_{world}"
        extra = "" if world == "synthetic" else f" dataset={world} sweep.name={name}"
        return [
            *lines,
            f"No records in {name} yet. They come from:",
            "",
            "```bash",
            *(f"python -m ippal.sweep -m experiment={preset}{extra}" for preset in PRESETS),
            f"python -m ippal.report.study --collect sweeps/{name} docs/studies/{name}",
            "```",
            "",
        ]
    lines += [
        f"T1: sparse + pseudo labels reach >= {MIOU_SHARE:.0%} of the dense-label final mIoU of the same planner "
        f"with <= {PIXEL_SHARE:.0%} of its human pixels (a comparison meets it when the 95 % interval of the "
        "per-seed mIoU ratio lies at or above it and every seed stayed within the pixel share).",
        "",
        "| comparison | final mIoU ratio [95 % CI] | human pixels (largest share) | target |",
        "|---|---|---|---|",
    ]
    lines += _ratio_rows(targets["T1"])
    lines += [
        "",
        "For reference (not part of T1): the same ratio for the sparse human labels alone, without pseudo labels.",
        "",
        "| comparison | final mIoU ratio [95 % CI] | human pixels (largest share) | would meet T1's bar |",
        "|---|---|---|---|",
        *_ratio_rows(targets.get("T1_reference", [])),
    ]
    lines += [
        "",
        "T2: at equal human pixel cost, uncertainty-chosen pixels beat random pixels (Δ = uncertainty − random; "
        "primary: the mean mIoU over the labelled-pixel range common to the pair's jobs).",
        "",
        "| comparison | Δ AUC mIoU over pixels [95 % CI] | Δ final mIoU [95 % CI] | range (pixels) | interval vs 0 |",
        "|---|---|---|---|---|",
    ]
    lines += _difference_rows(targets["T2"])
    lines += [
        "",
        "What pseudo labels add (a control, not a target): the same sparse annotator with minus without them.",
        "",
        "| comparison | Δ AUC mIoU over pixels [95 % CI] | Δ final mIoU [95 % CI] | range (pixels) | interval vs 0 |",
        "|---|---|---|---|---|",
        *_difference_rows(targets.get("pseudo_labels", [])),
        "",
        "Why pseudo labels and uncertainty pixels do what they do is measured apart, on the jobs of the synthetic "
        "and the dubai world, by re-training each job's final labelled set with its labels changed (true classes "
        "at the same pixels, random pixels, dense labels, a lower pseudo weight; the human pixels moved to random "
        "ones): [labelling.md](labelling.md#why-pseudo-labels-lower-the-miou-a-re-training-ablation) "
        "(dubai: [its own section](labelling.md#on-the-dubai-world)).",
    ]
    return [*lines, ""]


def _ratio_rows(results: Sequence[Mapping[str, Any]]) -> list[str]:
    rows = []
    for r in results:
        share = "—" if r["pixel_share_max"] is None else f"{r['pixel_share_max']:.2%}"
        rows.append(f"| {r['label']} | {_interval(r['miou_ratio'], signed=False)} | {share} | {r['result']} |")
    return rows


def _difference_rows(results: Sequence[Mapping[str, Any]]) -> list[str]:
    rows = []
    for r in results:
        span = r["common_range"]
        cells = [
            r["label"],
            _interval(r["auc_miou"]),
            _interval(r["final_miou"]),
            f"{span[0]:.0f}–{span[1]:.0f}" if span else "—",
            r["result"],
        ]
        rows.append("| " + " | ".join(cells) + " |")
    return rows
