#!/usr/bin/env bash
# Run issue 12's and issue 13's studies in the planned order, each resumable (a finished job is never run again:
# sweep.resume), collecting each study's finished jobs into docs/studies/<study>/jobs/ after it and
# rebuilding every report and docs/findings.md at the end. Stop it any time; run it again to continue.
#
#   bash scripts/run_studies.sh              # the synthetic world: all studies (~285 jobs)
#   bash scripts/run_studies.sh dubai        # dataset=dubai: the planner study's part 1, the
#                                            # acquisition grid and the labelling study, seeds 0-2
#
# Order: the jobs that decide C1 and C4 and the mechanism first (planners with controls, part 1; the
# acquisition grid's seeds 0-2), the labelling study (dense vs sparse vs pseudo labels, issue 13), then
# the acquisition grid's seeds 3-4, the rest of the planner study, the mapping ablation, the robustness
# axes. Jobs that are the same config in two studies run once (sweep.reuse copies the finished one).
# Commit docs/studies/ (and docs/findings.*) whenever a study has collected new jobs.
set -euo pipefail
cd "$(dirname "$0")/.."
world="${1:-synthetic}"
if [[ "$world" == synthetic ]]; then
    order=(study_planners_core:study_planners study_acquisition:study_acquisition:seed=0,1,2
           study_labelling:study_labelling
           study_acquisition:study_acquisition
           study_planners:study_planners study_mapping:study_mapping study_robustness:study_robustness)
    extra=()
else
    order=(study_planners_core:study_planners study_acquisition:study_acquisition
           study_labelling:study_labelling)
    extra=("dataset=$world" "seed=0,1,2")
fi
for entry in "${order[@]}"; do  # preset:study[:override]
    IFS=: read -r preset name first <<<"$entry"
    args=()
    [[ -n "$first" ]] && args=("$first")
    if [[ "$world" != synthetic ]]; then
        name="${name}_${world}"
        args=("${extra[@]}" "sweep.name=$name")
    fi
    python -m ippal.sweep -m "experiment=$preset" "${args[@]}" || echo "warning: $preset had failed jobs" >&2
    python -m ippal.report.study --collect "sweeps/$name" "docs/studies/$name"
done
python -m ippal.report.study --all docs/studies
for study in docs/studies/study_labelling*/; do  # the labelling study's cost is labelled pixels
    [[ -d "$study/jobs" ]] && python -m ippal.report.study --cost pixels "$study"
done
