"""The paper's robustness axes per world, judged from the robustness study's committed records (issue 12).

Source: ``docs/studies/study_robustness`` (``study_robustness_<world>`` for another world), the preset
``conf/experiment/study_robustness.yaml``: coverage, CMA-ES and MCTS with bald_mc, from three start corners
(``mission.start``), each with the pre-trained network and with a randomly initialised one
(``pretrain.enabled``: false, every re-training starts from random weights). Pairs: the same seed, world,
start corner, initialisation and every other identifying factor (:func:`ippal.report.findings.pairs_of`).

* **R1, C1 from every start corner.** Per initialisation: CMA-ES and MCTS against coverage, from each
  start corner, with the paired Δ AUC mIoU, Δ final mIoU and the images to reach coverage's final mIoU
  (:func:`ippal.report.findings.compare`, as C1). Its verdict follows C1's rule
  (:func:`ippal.report.findings.verdict`) over the comparisons of that initialisation: *supported* when
  every start corner's interval lies above 0, so the pre-trained row asks whether C1 survives another start
  corner, the random row whether it holds without pre-training.
* **What pre-training gives** (a control, it decides nothing): the same planner and start corner with the
  pre-trained network minus with random weights, so that R1's random row can be read against how much
  lower every planner starts.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ippal.report.findings import Comparison, compare, difference_text, reach_text, sweep_commands, verdict
from ippal.report.records import JobRecord

STUDY = "study_robustness"
"""The source study (its presets: :data:`ippal.report.findings.SWEEPS`)."""
ACTIVE = ("cmaes", "mcts")
"""The planners R1 compares with coverage."""
PLANNERS = ("coverage", *ACTIVE)
INITS = (True, False)
"""``pretrain.enabled``: the pre-trained network, then random initialisation."""


def init_text(pretrained: bool) -> str:
    return "pre-trained" if pretrained else "random init"


def _starts(records: Sequence[JobRecord]) -> list[str]:
    """The start corners in the records, top_left (every other study's start) first."""
    return sorted({str(r.config["mission.start"]) for r in records}, key=lambda s: (s != "top_left", s))


def start_comparisons(records: Sequence[JobRecord], pretrained: bool) -> list[dict[str, Any]]:
    """R1 for one initialisation: each active planner against coverage from each start corner."""
    out = []
    for planner in ACTIVE:
        for start in _starts(records):
            where = {"acquisition": "bald_mc", "mission.start": start, "pretrain.enabled": pretrained}
            label = f"{planner} vs coverage, start {start}"
            out.append(
                compare(
                    records,
                    Comparison(label, {**where, "planner": planner}, {**where, "planner": "coverage"}),
                    reach=True,
                )
            )
    return out


def pretraining_effect(records: Sequence[JobRecord]) -> list[dict[str, Any]]:
    """Per planner and start corner: the pre-trained network minus random initialisation."""
    out = []
    for planner in PLANNERS:
        for start in _starts(records):
            where = {"planner": planner, "acquisition": "bald_mc", "mission.start": start}
            label = f"{planner}, start {start}: pre-trained vs random init"
            out.append(
                compare(
                    records,
                    Comparison(label, {**where, "pretrain.enabled": True}, {**where, "pretrain.enabled": False}),
                )
            )
    return out


def robustness(records: Sequence[JobRecord]) -> dict[str, Any]:
    """R1 per initialisation and the pre-training control over one world's records (just the job count when
    there are none)."""
    if not records:
        return {"jobs": 0}
    r1 = {}
    for pretrained in INITS:
        results = start_comparisons(records, pretrained)
        r1[init_text(pretrained)] = {"verdict": verdict(results), "comparisons": results}
    return {"jobs": len(records), "starts": _starts(records), "R1": r1, "pretraining": pretraining_effect(records)}


def markdown_lines(world: str, data: Mapping[str, Any]) -> list[str]:
    """The robustness section of one world on the findings page."""
    lines = [f"### Robustness ({world}): the start corner and the initialisation, from {STUDY}", ""]
    if not data["jobs"]:
        name = STUDY if world == "synthetic" else f"{STUDY}_{world}"
        return [
            *lines,
            f"No records in {name} yet. They come from:",
            "",
            "```bash",
            *sweep_commands(STUDY, world),
            "```",
            "",
        ]
    lines += [
        f"R1: C1 from every start corner ({', '.join(data['starts'])}), judged by C1's rule over the start "
        "corners of one initialisation: with the pre-trained network (does C1 survive another start?) and with a "
        "randomly initialised one (does it hold without pre-training?).",
        "",
        "| initialisation | R1 verdict |",
        "|---|---|",
        *(f"| {init} | **{r['verdict']}** |" for init, r in data["R1"].items()),
        "",
        "| initialisation | comparison | n pairs | Δ AUC mIoU [95 % CI] | Δ final mIoU [95 % CI] | AUC range (images) "
        "| images to reach coverage's final mIoU | interval vs 0 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for init, r in data["R1"].items():
        for c in r["comparisons"]:
            span = c["common_range"]
            cells = [
                init,
                c["label"],
                str(c["auc_miou"]["n"]),
                difference_text(c["auc_miou"]),
                difference_text(c["final_miou"]),
                f"{span[0]:.0f}–{span[1]:.0f}" if span else "—",
                reach_text(c),
                c["result"],
            ]
            lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "What pre-training gives (a control, not a verdict): the same planner and start corner, pre-trained minus "
        "randomly initialised.",
        "",
        "| comparison | Δ AUC mIoU [95 % CI] | Δ final mIoU [95 % CI] | AUC range (images) | interval vs 0 |",
        "|---|---|---|---|---|",
    ]
    for c in data["pretraining"]:
        span = c["common_range"]
        cells = [
            c["label"],
            difference_text(c["auc_miou"]),
            difference_text(c["final_miou"]),
            f"{span[0]:.0f}–{span[1]:.0f}" if span else "—",
        ]
        lines.append("| " + " | ".join([*cells, c["result"]]) + " |")
    return [*lines, ""]
