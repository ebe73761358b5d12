"""The paper's claims, per world, judged from the committed job records of the studies (issue 12), issue 13's
labelling targets (:mod:`ippal.report.label_findings`) and the robustness axes, start corner and initialisation
(:mod:`ippal.report.robustness_findings`).

Each claim is a set of *comparisons*: a treatment group against a reference group of one source study
(``docs/studies/<study>/jobs/*.json`` and ``docs/studies/<study>_<world>/``), paired seed by seed
(same seed, same world, the same value of every other identifying factor;
:data:`ippal.report.records.FACTORS`). Per comparison, over its pairs:

* **Δ AUC mIoU** (the primary metric): the mean mIoU level over the labelled-image range common to
  every job of the comparison (:func:`ippal.report.comparison.common_range`,
  :func:`ippal.report.curves.mean_level`), treatment minus reference, mean and 95 % t-interval
  (``ddof=1``; :func:`ippal.report.stats.paired_difference`), with n pairs;
* **Δ final mIoU**, the same for the last evaluation;
* for C1, the **images to reach** the reference's final mIoU of the same seed: the first measured
  point after the 0-image point at or above it (:func:`ippal.report.curves.images_to_reach`);
* **where Δ AUC mIoU comes from**: the same paired difference of each class's IoU level over the same
  range, divided by the number of classes (:func:`class_levels`), so that the classes' shares sum to
  Δ AUC mIoU (mIoU is the plain mean of the per-class IoU in every record), and what the other classes
  give together without the class of the largest share, pair by pair with its own interval.

Verdict of a claim (:func:`verdict`): *supported* when the interval of Δ AUC lies above 0 for every
comparison, *not supported* when it lies below 0 for one of them (the claim's direction contradicted),
*inconclusive* otherwise (an interval across 0, fewer than 2 pairs, a required comparison without
records), *not measured* when no comparison has a pair. The mechanism lines compare each planner's
bald_mc with the ``random`` and ``uniform`` acquisition controls of the same study and say in words
whether the uncertainty score adds anything to where the planner flies; a win is put down to the flight
alone (not to the uncertainty) only where bald_mc does not beat a control *and* the planner with that
control in its place wins the same comparison too.

    python -m ippal.report.findings docs/studies                 # docs/findings.md and docs/findings.json
    python -m ippal.report.study --all docs/studies              # every study report, then the same page
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ippal.core.atomic import atomic_write_text
from ippal.core.errors import DataError, IppalError
from ippal.core.jsonio import write_json
from ippal.core.logs import configure_logging
from ippal.report.comparison import common_range, job_seconds
from ippal.report.curves import images_to_reach, mean_level
from ippal.report.records import FACTORS, JobRecord, as_number, load_records
from ippal.report.stats import paired_difference
from ippal.report.study_text import duration_text

logger = logging.getLogger("ippal.report.findings")  # not __name__: run as __main__, it would not be under "ippal"

WORLDS = ("synthetic", "dubai")
"""The worlds the page always has a section for (the default ``dataset=synthetic`` and ``dataset=dubai``);
any other ``dataset`` found in the records gets one too."""

SWEEPS: dict[str, tuple[str, ...]] = {
    "study_planners": ("study_planners_core", "study_planners"),
    "study_acquisition": ("study_acquisition",),
    "study_mapping": ("study_mapping",),
    "study_labelling": ("study_labelling",),
    "study_robustness": ("study_robustness",),
}
"""Source study -> the experiment presets (``conf/experiment/<preset>.yaml``) whose sweep produces its records."""

CONTROLS = ("random", "uniform")
"""The acquisition controls: a score without uncertainty (seeded noise; a constant)."""

FLIES = (
    "{planner}'s win over {reference} does not need the uncertainty score: it comes from where {planner} flies "
    "(spread, T and the prior)"
)
"""What a planner's win means when its bald_mc does not beat a control (C1, C3)."""


@dataclass(frozen=True)
class Comparison:
    """Treatment minus reference: the config values (record keys) that select each group."""

    label: str
    treatment: Mapping[str, Any]
    reference: Mapping[str, Any]
    required: bool = True
    """A comparison that is not required (frontier in C1) is left out of the verdict where it has no records."""


@dataclass(frozen=True)
class Claim:
    key: str
    text: str
    study: str
    reference_text: str
    """What the treatment beats in the claim, in words (``coverage``)."""
    planners: tuple[str, ...]
    """The planners whose bald_mc is compared with the controls (the mechanism); empty: none in the study."""
    unbeaten: str = FLIES
    """What the claim's wins mean where bald_mc does not beat a control (``{planner}``, ``{reference}``)."""

    def comparisons(self, records: Sequence[JobRecord]) -> list[Comparison]:
        return COMPARISONS[self.key](records)


def _c1(records: Sequence[JobRecord]) -> list[Comparison]:
    coverage = {"planner": "coverage", "acquisition": "bald_mc"}
    return [
        Comparison(f"{p} vs coverage", {"planner": p, "acquisition": "bald_mc"}, coverage, required=p != "frontier")
        for p in ("cmaes", "mcts", "frontier")
    ]


def _c2(records: Sequence[JobRecord]) -> list[Comparison]:
    rates = sorted({float(r.config["mapping.sensor_rate_hz"]) for r in records})
    out = []
    for planner in ("frontier", "cmaes", "mcts"):
        for rate in rates or [None]:
            where = {"planner": planner} if rate is None else {"planner": planner, "mapping.sensor_rate_hz": rate}
            name = f"{planner}, informed prior on vs off" + ("" if rate is None else f", sensor {rate:g} Hz")
            out.append(
                Comparison(name, {**where, "mapping.informed_prior": True}, {**where, "mapping.informed_prior": False})
            )
    return out


def _c3(records: Sequence[JobRecord]) -> list[Comparison]:
    local = {"planner": "local", "acquisition": "bald_mc"}
    return [Comparison(f"{p} vs local", {"planner": p, "acquisition": "bald_mc"}, local) for p in ("cmaes", "mcts")]


def _c4(records: Sequence[JobRecord]) -> list[Comparison]:
    return [
        Comparison(f"{p}: {a} vs {b}", {"planner": p, "acquisition": a}, {"planner": p, "acquisition": b})
        for p in ("cmaes", "mcts")
        for a in ("bald_mc", "bald_ensemble")
        for b in ("entropy", "novelty")
    ]


COMPARISONS = {"C1": _c1, "C2": _c2, "C3": _c3, "C4": _c4}

CLAIMS = (
    Claim(
        "C1",
        "Active (map-based) planners need fewer labelled images than coverage",
        "study_planners",
        "coverage",
        ("cmaes", "mcts", "frontier"),
    ),
    Claim("C2", "The informed prior helps the map-based planners", "study_mapping", "the uninformed prior", ()),
    Claim("C3", "Map-based planners beat the local planner", "study_planners", "local", ("cmaes", "mcts", "local")),
    Claim(
        "C4",
        "Bayesian objectives beat entropy and novelty",
        "study_acquisition",
        "entropy and novelty",
        ("cmaes", "mcts"),
        "{planner}'s win over {reference} says that they do worse than a score without uncertainty, not that the "
        "Bayesian score helps",
    ),
)


# --------------------------------------------------------------------------- statistics
def _matches(record: JobRecord, where: Mapping[str, Any]) -> bool:
    return all(record.config.get(k) == v for k, v in where.items())


def _comparable(value: Any) -> str:
    """A factor's value as a key: numbers as floats (a sensor rate of ``1`` and ``1.0`` are one value)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return repr(float(value))
    return repr(value)


def pairs_of(
    records: Sequence[JobRecord], comparison: Comparison, same_platform: bool = True
) -> list[tuple[JobRecord, JobRecord]]:
    """(treatment, reference) jobs of the same seed, computed on the same platform
    (:attr:`JobRecord.platform_key`: two platforms' jobs start from different pre-trained networks), with the
    same value of every factor the comparison does not select on, sorted by seed. ``same_platform=False``:
    regardless of platform (to name the jobs left unpaired)."""
    fixed = set(comparison.treatment) | set(comparison.reference)

    def key(record: JobRecord) -> tuple:
        values = dict(zip(FACTORS, record.factors(), strict=True))
        platform = record.platform_key if same_platform else None
        return (record.seed, platform, *(_comparable(values[k]) for k in FACTORS if k not in fixed))

    reference = {key(r): r for r in records if _matches(r, comparison.reference)}
    pairs = [(r, reference[key(r)]) for r in records if _matches(r, comparison.treatment) and key(r) in reference]
    return sorted(pairs, key=lambda p: (p[0].seed, p[0].name))


def class_levels(job: JobRecord, span: tuple[float, float], cost: str = "images") -> dict[str, float]:
    """Each class's share of ``job``'s AUC mIoU over ``span``: the mean level of its ``per_class_iou`` curve
    divided by the number of classes of the first record row (NaN where the class lacks an IoU somewhere), so
    that the shares sum to the AUC mIoU wherever every class has an IoU in every row."""
    x = job.curve("miou", cost)[0]
    names = sorted(job.rows[0].get("per_class_iou") or {})
    return {
        name: mean_level(
            x, [as_number((r.get("per_class_iou") or {}).get(name)) for r in job.rows], *span, unit=f"labelled {cost}"
        )
        / len(names)
        for name in names
    }


def compare(
    records: Sequence[JobRecord], comparison: Comparison, reach: bool = False, cost: str = "images"
) -> dict[str, Any]:
    """The paired differences of ``comparison`` (see the module docstring); with ``reach``, also the images the
    treatment needs to reach the reference's final mIoU of the same seed. ``cost``: the label cost the AUC
    runs over (:data:`ippal.report.records.COSTS`: labelled images, or human pixels)."""
    pairs = pairs_of(records, comparison)
    span = common_range([job for pair in pairs for job in pair], cost) if pairs else None
    auc: tuple[dict[int, float], dict[int, float]] = ({}, {})
    final: tuple[dict[int, float], dict[int, float]] = ({}, {})
    by_class: tuple[dict[str, dict[int, float]], dict[str, dict[int, float]]] = ({}, {})
    for i, pair in enumerate(pairs):
        for side, job in enumerate(pair):
            x, y = job.curve("miou", cost)
            if span is not None:
                auc[side][i] = mean_level(x, y, *span, unit=f"labelled {cost}")
                for name, level in class_levels(job, span, cost).items():
                    by_class[side].setdefault(name, {})[i] = level
            final[side][i] = y[-1]
    out: dict[str, Any] = {
        "label": comparison.label,
        "treatment": dict(comparison.treatment),
        "reference": dict(comparison.reference),
        "required": comparison.required,
        "seeds": [t.seed for t, _ in pairs],
        "jobs": [[t.name, r.name] for t, r in pairs],
        "common_range": list(span) if span else None,
        "auc_miou": paired_difference(*auc).to_dict(),
        "final_miou": paired_difference(*final).to_dict(),
        "auc_miou_by_class": {
            name: paired_difference(values, by_class[1].get(name, {})).to_dict()
            for name, values in sorted(by_class[0].items())
        },
    }
    out["auc_miou_without_largest"] = _without_largest(out, auc, by_class)
    if apart := len(pairs_of(records, comparison, same_platform=False)) - len(pairs):
        out["other_platform_pairs"] = apart  # same seed and factors, but computed on two platforms: not paired
    out["result"] = side_of(out["auc_miou"])
    if reach:
        per_seed = {t.seed: images_to_reach(*t.curve("miou"), r.curve("miou")[1][-1]) for t, r in pairs}
        hits = [v for v in per_seed.values() if v is not None]
        ref_images = [float(r.rows[-1]["labelled_images"]) for _, r in pairs]
        out["to_reach"] = {
            "per_seed": per_seed,
            "reached": len(hits),
            "of": len(per_seed),
            "mean_images": sum(hits) / len(hits) if hits else None,
            "reference_final_images": sum(ref_images) / len(ref_images) if ref_images else None,
        }
    return out


def _without_largest(
    result: Mapping[str, Any],
    auc: tuple[dict[int, float], dict[int, float]],
    by_class: tuple[dict[str, dict[int, float]], dict[str, dict[int, float]]],
) -> dict[str, Any] | None:
    """Δ AUC mIoU less the share of the class that makes most of it (in its direction), pair by pair: what the
    other classes give together, with its own interval; None without a class split or a difference."""
    shares, total = result["auc_miou_by_class"], result["auc_miou"]
    if not shares or not total["n"] or not math.isfinite(total["mean"]) or total["mean"] == 0:
        return None
    name = max(shares, key=lambda k: shares[k]["mean"] * math.copysign(1, total["mean"]))
    levels = [by_class[side].get(name, {}) for side in (0, 1)]
    if any(set(levels[side]) != set(a) for side, a in enumerate(auc)):
        return None  # a job without that class's IoU: no pair-by-pair rest
    rest = tuple({i: a[i] - levels[side][i] for i in a} for side, a in enumerate(auc))
    return {"class": name, **paired_difference(*rest).to_dict()}


def side_of(difference: Mapping[str, Any]) -> str:
    """``above`` / ``below`` (the 95 % interval lies above / below 0), ``overlaps``, ``too few`` (one pair) or
    ``not measured`` (no pair)."""
    n, (lo, hi) = difference["n"], difference["ci95"]
    if n == 0:
        return "not measured"
    if n < 2 or not (math.isfinite(lo) and math.isfinite(hi)):
        return "too few"
    return "above" if lo > 0 else "below" if hi < 0 else "overlaps"


def verdict(results: Sequence[Mapping[str, Any]]) -> str:
    """The claim's verdict from its comparisons' results (see the module docstring)."""
    counted = [r for r in results if r["required"] or r["result"] != "not measured"]
    if all(r["result"] == "not measured" for r in counted):
        return "not measured"
    if any(r["result"] == "below" for r in counted):
        return "not supported"
    return "supported" if all(r["result"] == "above" for r in counted) else "inconclusive"


def mechanism(records: Sequence[JobRecord], claim: Claim, results: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per planner of ``claim``: bald_mc against each control of the same planner, and the words they give."""
    out = []
    for planner in claim.planners:
        versus = {
            c: compare(
                records,
                Comparison(
                    f"{planner}: bald_mc vs {c}",
                    {"planner": planner, "acquisition": "bald_mc"},
                    {"planner": planner, "acquisition": c},
                ),
            )
            for c in CONTROLS
        }
        won = [r for r in results if r["treatment"].get("planner") == planner and r["result"] == "above"]
        wins = [r["label"] for r in won]
        # The control in bald_mc's place against each reference bald_mc beat: does the win survive without
        # the uncertainty score?
        without = {
            c: [
                compare(
                    records,
                    Comparison(
                        f"{planner} with {c}: {r['label']}",
                        {**r["treatment"], "acquisition": c},
                        r["reference"],
                    ),
                )
                for r in won
            ]
            for c in CONTROLS
        }
        out.append(
            {
                "planner": planner,
                "versus": versus,
                "wins": wins,
                "controls_win": without,
                "text": _mechanism_words(planner, claim, versus, wins, without),
            }
        )
    return out


def _reference_name(reference: Mapping[str, Any], claim: Claim) -> str:
    """The reference group in words: its acquisition in C4 (the planner is the treatment's), else its planner."""
    return str(reference["acquisition" if claim.key == "C4" else "planner"])


def _mechanism_words(
    planner: str,
    claim: Claim,
    versus: Mapping[str, Mapping[str, Any]],
    wins: Sequence[str],
    without: Mapping[str, Sequence[Mapping[str, Any]]],
) -> str:
    """One sentence from the numbers: does ``planner``'s bald_mc beat the controls, and what that says of its wins.

    ``without``: per control, the comparisons of ``wins`` with the control in bald_mc's place. A win is put down to
    where the planner flies only if bald_mc does not beat a control *and* the planner with that control wins too;
    where the control's own win is not shown, what the win owes to the uncertainty score is left open."""
    measured = {c: v for c, v in versus.items() if v["result"] != "not measured"}
    if not measured:
        return f"{planner}: no {' / '.join(CONTROLS)} jobs of this planner in {claim.study}: not measured."
    numbers = "; ".join(f"bald_mc − {c}: {difference_text(v['auc_miou'])}" for c, v in measured.items())
    missing = [c for c in CONTROLS if c not in measured]
    tail = f" ({', '.join(missing)} not measured)" if missing else ""
    lost = [c for c, v in measured.items() if v["result"] == "below"]
    unbeaten = [c for c, v in measured.items() if v["result"] == "overlaps"]
    few = [c for c, v in measured.items() if v["result"] == "too few"]
    if lost:
        words = f"the {' and '.join(lost)} control does better than bald_mc: the uncertainty score hurts {planner} here"
    elif unbeaten and wins:
        own = {c: list(without.get(c, [])) for c in unbeaten}
        shown = [c for c in unbeaten if own[c] and all(r["result"] == "above" for r in own[c])]
        own_text = "; ".join(
            f"with {c} vs {_reference_name(r['reference'], claim)}: {difference_text(r['auc_miou'])}"
            for c in unbeaten
            for r in own[c]
        )
        if shown == unbeaten:
            words = (
                f"bald_mc does not beat {' or '.join(unbeaten)}, and {planner} with {' and with '.join(unbeaten)} "
                f"beats {claim.reference_text} as well ({own_text}): "
                + claim.unbeaten.format(planner=planner, reference=claim.reference_text)
            )
        else:
            words = (
                f"bald_mc does not beat {' or '.join(unbeaten)}, but {planner} with "
                f"{' or '.join(c for c in unbeaten if c not in shown)} is not shown to beat {claim.reference_text} "
                f"({own_text or 'not measured'}): what {planner}'s win owes to the uncertainty score is open"
            )
    elif unbeaten:
        words = f"bald_mc does not beat {' or '.join(unbeaten)}: no effect of the uncertainty score itself is shown"
    elif few:
        words = f"one pair against {' and '.join(few)}: too few to tell what the uncertainty score adds"
    else:
        words = f"bald_mc beats {' and '.join(measured)}: the uncertainty score adds to where {planner} flies"
    return f"{planner} (Δ AUC mIoU, {numbers}): {words}{tail}."


# --------------------------------------------------------------------------- the records
def study_folders(root: Path, study: str) -> list[Path]:
    """``root/<study>`` and ``root/<study>_<world>`` holding ``jobs/*.json``."""
    return sorted(
        p.parent
        for p in Path(root).glob(f"{study}*/jobs")
        if p.is_dir() and (p.parent.name == study or p.parent.name.startswith(study + "_")) and any(p.glob("*.json"))
    )


def sweep_commands(study: str, world: str) -> list[str]:
    """The commands that produce ``study``'s records in ``world`` (another world than the synthetic one: seeds
    0-2, in a sweep folder of its own, as ``scripts/run_studies.sh`` runs it)."""
    name = study if world == "synthetic" else f"{study}_{world}"
    extra = "" if world == "synthetic" else f" dataset={world} seed=0,1,2 sweep.name={name}"
    return [f"python -m ippal.sweep -m experiment={preset}{extra}" for preset in SWEEPS[study]] + [
        f"python -m ippal.report.study --collect sweeps/{name} docs/studies/{name}",
        "python -m ippal.report.study --all docs/studies  # every study report and this page",
    ]


def findings(root: Path) -> dict[str, Any]:
    """Every claim in every world from the records under ``root`` (the content of ``findings.json``)."""
    sources: dict[str, list[JobRecord]] = {}
    folders = []
    for study in SWEEPS:
        sources[study] = []
        for folder in study_folders(root, study):
            records = load_records(folder)
            sources[study] += records
            folders.append({"study": folder.name, "jobs": len(records), "seconds": job_seconds(records)})
    found = sorted({str(r.config["dataset"]) for rs in sources.values() for r in rs} - set(WORLDS))
    worlds: dict[str, Any] = {}
    for world in (*WORLDS, *found):
        claims = {}
        for claim in CLAIMS:
            records = [r for r in sources[claim.study] if r.config["dataset"] == world]
            results = [compare(records, c, reach=claim.key == "C1") for c in claim.comparisons(records)]
            claims[claim.key] = {
                "claim": claim.text,
                "study": claim.study,
                "jobs": len(records),
                "verdict": verdict(results),
                "comparisons": results,
                "mechanism": mechanism(records, claim, results),
                "commands": sweep_commands(claim.study, world),
            }
        worlds[world] = claims
    # Issue 13's targets (ippal.report.label_findings builds on this module's pairing, hence the late import).
    from ippal.report.label_findings import label_targets

    labelling = {
        world: label_targets([r for r in sources["study_labelling"] if r.config["dataset"] == world])
        for world in worlds
    }
    from ippal.report.robustness_findings import robustness

    robust = {
        world: robustness([r for r in sources["study_robustness"] if r.config["dataset"] == world]) for world in worlds
    }
    return {"studies": folders, "worlds": worlds, "labelling": labelling, "robustness": robust}


# --------------------------------------------------------------------------- rendering
def difference_text(d: Mapping[str, Any]) -> str:
    if d["n"] == 0:
        return "no pairs"
    if d["n"] < 2 or not math.isfinite(d["half"]):
        return f"{d['mean']:+.3f} (n=1, no interval)"
    lo, hi = d["ci95"]
    return f"{d['mean']:+.3f} [{lo:+.3f}, {hi:+.3f}] (n={d['n']})"


def reach_text(r: Mapping[str, Any]) -> str:
    reach = r["to_reach"]
    if not reach["of"]:
        return "—"
    mean = "not reached" if reach["mean_images"] is None else f"{reach['mean_images']:.0f}"
    return f"{mean} ({reach['reached']}/{reach['of']} seeds; coverage ends at {reach['reference_final_images']:.0f})"


RULE = (
    "Verdict rule: a claim is **supported** if the 95 % Student-t interval (sample std, ddof = 1) of the mean "
    "paired per-seed difference of its primary metric, Δ AUC mIoU, lies above 0 for every comparison of the claim; "
    "**not supported** if it lies below 0 (the opposite direction) for at least one comparison; **inconclusive** "
    "otherwise, including a comparison with fewer than 2 pairs or a required comparison without records; **not "
    "measured** when the source study has no records of the compared groups in this world. Comparisons marked "
    "(optional) count only where they have records. Pairs: the same seed, the same world and the same value of "
    "every other identifying factor. AUC: the mean mIoU level over the labelled-image range every job of the "
    "comparison measured (trapezoids on measured points, never extrapolated). Images to reach: the first measured "
    "point after the pre-trained (0-image) one at or above coverage's final mIoU of the same seed, never "
    "interpolated (mean over the seeds that reach it)."
)


def markdown(data: Mapping[str, Any]) -> str:
    """``findings.md``: the studies used, the rule, then per world and claim the verdict, the comparisons and the
    mechanism."""
    lines = [
        "# Findings: the paper's claims per world",
        "",
        "Generated by `python -m ippal.report.findings docs/studies` (also run by "
        "`python -m ippal.report.study --all docs/studies`) from the committed job records "
        "`docs/studies/<study>/jobs/*.json` alone; do not edit by hand. Numbers: [findings.json](findings.json).",
        "",
    ]
    if data["studies"]:
        lines += ["Records used:", "", "| study | jobs (copied) | job time (all; median per job) |", "|---|---|---|"]
        for s in data["studies"]:
            sec = s["seconds"]
            time = (
                f"{duration_text(sec['jobs_total'])}; {duration_text(sec['job_median'])} ({sec['jobs_timed']} timed)"
                if sec["jobs_total"] is not None
                else "not recorded"
            )
            copied = sec.get("jobs_reused") or 0
            jobs = f"{s['jobs']} ({copied})" if copied else str(s["jobs"])
            lines.append(f"| [{s['study']}](studies/{s['study']}/report.md) | {jobs} | {time} |")
        total = sum(s["jobs"] for s in data["studies"])
        copies = sum(s["seconds"].get("jobs_reused") or 0 for s in data["studies"])
        ran = f": {total - copies} jobs run, {copies} copies of a job of another study" if copies else ""
        lines += ["", f"{total} records in all{ran}. A copy's time is its source's (counted in both studies)."]
    else:
        lines.append("Records used: none yet (no `docs/studies/<study>/jobs/*.json`): every claim is not measured.")
    lines += [
        "",
        "Sources: C1 and C3 from study_planners, C2 from study_mapping, C4 from study_acquisition, the labelling "
        "targets (issue 13) from study_labelling, the start corner and the initialisation (R1) from "
        "study_robustness (`<study>_<world>` folders for another world, e.g. study_planners_dubai).",
        "",
        RULE,
        "",
    ]
    for world, claims in data["worlds"].items():
        lines += [f"## World: {world}", ""]
        lines += ["| claim | verdict | source study | jobs |", "|---|---|---|---|"]
        lines += [f"| {k}: {c['claim']} | **{c['verdict']}** | {c['study']} | {c['jobs']} |" for k, c in claims.items()]
        lines.append("")
        for key, c in claims.items():
            lines += [f"### {key} ({world}): {c['claim']} — {c['verdict']}", ""]
            if c["verdict"] == "not measured":
                lines += [
                    f"No records of the compared groups in {c['study']} for {world}. They come from:",
                    "",
                    "```bash",
                ]
                lines += [*c["commands"], "```", ""]
                continue
            reach = key == "C1"
            head = "| comparison | n pairs | Δ AUC mIoU [95 % CI] | Δ final mIoU [95 % CI] | AUC range (images) |"
            lines += [head + (" images to reach coverage's final mIoU |" if reach else "") + " interval vs 0 |"]
            lines.append("|---" * (7 if reach else 6) + "|")
            for r in c["comparisons"]:
                span = r["common_range"]
                cells = [
                    r["label"] + ("" if r["required"] else " (optional)"),
                    str(r["auc_miou"]["n"]) + _unpaired_text(r.get("other_platform_pairs")),
                    difference_text(r["auc_miou"]),
                    difference_text(r["final_miou"]),
                    f"{span[0]:.0f}–{span[1]:.0f}" if span else "—",
                ]
                cells += [reach_text(r)] if reach else []
                lines.append("| " + " | ".join([*cells, r["result"]]) + " |")
            lines.append("")
            lines += _class_lines(c["comparisons"])
            if c["mechanism"]:
                lines += ["Mechanism (the same planner's bald_mc against the `random` and `uniform` controls):", ""]
                lines += [f"- {m['text']}" for m in c["mechanism"]]
            else:
                lines.append(f"Mechanism: {c['study']} has no `random` / `uniform` control jobs.")
            lines.append("")
        if world in data.get("labelling", {}):
            from ippal.report.label_findings import markdown_lines

            lines += markdown_lines(world, data["labelling"][world])
        if world in data.get("robustness", {}):
            from ippal.report.robustness_findings import markdown_lines as robustness_lines

            lines += robustness_lines(world, data["robustness"][world])
    return "\n".join(lines).rstrip("\n") + "\n"


def _class_lines(comparisons: Sequence[Mapping[str, Any]]) -> list[str]:
    """A table of where each comparison's Δ AUC mIoU comes from, class by class; nothing if none has pairs."""
    shown = [r for r in comparisons if r["auc_miou"]["n"] and r.get("auc_miou_by_class")]
    if not shown:
        return []
    names = sorted({name for r in shown for name in r["auc_miou_by_class"]})
    lines = [
        "Where Δ AUC mIoU comes from: each class's paired Δ AUC IoU over the same range, divided by the number of "
        f"classes ({len(names)}), so that a row sums to the comparison's Δ AUC mIoU (mean [95 % CI]):",
        "",
        "| comparison | " + " | ".join(names) + " |",
        "|---" * (len(names) + 1) + "|",
    ]
    for r in shown:
        cells = [_short(r["auc_miou_by_class"][n]) if n in r["auc_miou_by_class"] else "—" for n in names]
        lines.append(f"| {r['label']} | " + " | ".join(cells) + " |")
    lines.append("")
    # The largest share only where the comparison shows an effect: a share of a difference that may be 0 means nothing.
    largest = []
    for r in shown:
        total = r["auc_miou"]["mean"]
        if r["result"] not in ("above", "below") or not total:
            continue
        rest = r.get("auc_miou_without_largest")
        if rest is None:
            continue
        share = r["auc_miou_by_class"][rest["class"]]
        largest.append(
            f"{r['label']}: {rest['class']}, {share['mean']:+.3f} of {total:+.3f} "
            f"({100 * share['mean'] / total:.0f} %; the other classes together {_short(rest)}, {side_of(rest)} 0)"
        )
    if largest:
        lines += ["The largest share where the interval of Δ AUC mIoU excludes 0: " + "; ".join(largest) + ".", ""]
    return lines


def _short(d: Mapping[str, Any]) -> str:
    """``+0.012 [-0.003, +0.027]``: a paired difference without its n (the row's comparison says it)."""
    if d["n"] < 2 or not math.isfinite(d["half"]):
        return f"{d['mean']:+.3f}" if d["n"] else "—"
    lo, hi = d["ci95"]
    return f"{d['mean']:+.3f} [{lo:+.3f}, {hi:+.3f}]"


def _unpaired_text(count: int | None) -> str:
    """`` (+2 of two platforms, not paired)`` for a comparison with such jobs; nothing otherwise."""
    return f" (+{count} of two platforms, not paired)" if count else ""


def write_findings(root: Path, out: Path | None = None) -> dict[str, Any]:
    """Write ``out`` (default ``<root>/../findings.md``) and ``findings.json`` beside it from the records under
    ``root``; the data."""
    root = Path(root)
    if not root.is_dir():
        raise DataError(root, "no such studies folder (expected docs/studies, with <study>/jobs/*.json once collected)")
    out = Path(out) if out is not None else root.parent / "findings.md"
    data = findings(root)
    atomic_write_text(out, markdown(data))
    write_json(out.with_suffix(".json"), data)
    logger.info("findings: %s", out)
    return data


def main(argv: Sequence[str] | None = None) -> None:
    configure_logging()
    parser = argparse.ArgumentParser(description="The paper's claims per world from the studies' committed records.")
    parser.add_argument("root", help="the studies folder (docs/studies)")
    parser.add_argument("--out", default=None, help="the page (default: findings.md beside ROOT; findings.json too)")
    args = parser.parse_args(argv)
    out = Path(args.out) if args.out else None
    try:
        data = write_findings(Path(args.root), out)
    except IppalError as exc:
        logger.error("%s", exc)
        sys.exit(2)
    for world, claims in data["worlds"].items():
        logger.info("%s: %s", world, ", ".join(f"{k} {c['verdict']}" for k, c in claims.items()))


if __name__ == "__main__":
    main()
