#!/usr/bin/env bash
# Run issue 12's and issue 13's studies in the planned order, each resumable (a finished job is never run again:
# sweep.resume), collecting each study's finished jobs into docs/studies/<study>/jobs/ after it and
# rebuilding every report and docs/findings.md at the end. Stop it any time; run it again to continue.
#
#   bash scripts/run_studies.sh              # both worlds, in the order below
#   bash scripts/run_studies.sh synthetic    # the synthetic world only: every study
#   bash scripts/run_studies.sh dubai        # dataset=dubai only, seeds 0-2: every study
#
# Order: what decides C1 and C4, the mechanism and issue 13's targets first, on both worlds: the planner
# study's part 1 (planners with the controls), the acquisition grid's seeds 0-2 and the labelling study
# (dense vs sparse pixels of four annotators, with and without pseudo labels), synthetic, then the same
# on dubai; then the synthetic world's
# acquisition seeds 3-4, the planner study's whole grid (frontier, local, the random planners, and
# part 1's jobs again on this CPU; seeds 0-2, then 3-4) and the mapping ablation; then, dubai at seeds
# 0-2, the planner study's whole grid (C3: the local planner; part 1's jobs copied from the acquisition grid)
# and the mapping ablation (C2), so that C1-C4 are judged on both worlds; the robustness axes last,
# synthetic, then dubai (added 2026-12-24: most of dubai's C1 effect is one class that coverage's first
# mission from the default corner misses, so the start corners decide how far that effect holds).
# Jobs that are the same config in two studies run once (sweep.reuse copies the finished one).
# Commit docs/studies/ (and docs/findings.*) whenever a study has collected new jobs.
#
# Parallel jobs: IPPAL_STUDY_JOBS (default 2) jobs at a time through the joblib launcher, each with
# cores / IPPAL_STUDY_JOBS torch threads, for the entries marked parallel; 1 runs every study one job at a
# time with every core (Hydra's basic launcher). On the 2-core machine two 1-thread jobs trained a median
# 1.28x as many images per second as one 2-thread job (docs/benchmarks.md, "Parallel study jobs"). A CPU
# result repeats bit for bit only at its thread count (job.json and the records keep it), and comparisons
# pair jobs of the same seed, so every job of one seed that a comparison pairs runs with one launcher. The
# synthetic world's seeds 0-2 of the acquisition grid ran one job at a time on the Xeon and keep that
# launcher (they are only restored now); every other row runs two at a time: the planner study's part 1
# (its synthetic seeds 0-2 ran one at a time on the Xeon too, but no machine can extend them: see
# Platforms), the planner study's whole grid (seeds 0-2 with part 1's jobs again, then 3-4), seeds 3-4
# of the acquisition grid, the mapping and robustness studies (seeds 3-5 on the synthetic world: they
# copy the planner study's seeds 3-4), the labelling study and every study on dubai. (Were the Xeon's
# records ever matched by a machine again, ippal.config.platform.LEGACY, the acquisition grid's seeds
# 0-2 would still pair only with serial jobs.) Each parallel sweep follows a serial pass with
# sweep.shared_only=true that computes its shared stages (tile_dataset, pretrain) with every core.
#
# Platforms: a CPU result repeats only on the same kind of CPU (ippal.config.platform), and reports pair only
# jobs of one platform. Each sweep decides per seed (sweep.other_platforms=seed, ippal.pipeline.platform_plan):
# a seed all of whose jobs have results of one platform takes them (a finished row is only restored, on any
# machine); a seed with a job to run runs here whatever another platform made (a row that a later row
# extends at the same seeds, the planner study's part 1, is restored here and run again by that later
# row, whose grid holds it: until 2026-12-24 the whole grid excluded part 1's jobs, so its seeds 0-2 ran
# here the other planners only, which paired with no coverage, CMA-ES or MCTS job of theirs). The
# labelling study was two rows per world until 2026-12-24 (dense, random and uncertainty first, then impurity and superpixels, into one sweep folder): its second row ran the first's seeds on no
# machine again, so its jobs would never pair with the first's made on another platform; one grid per
# world does.
set -euo pipefail
cd "$(dirname "$0")/.."
only="${1:-}"
parallel="${IPPAL_STUDY_JOBS:-2}"
[[ "$parallel" =~ ^[1-9][0-9]*$ ]] || { echo "IPPAL_STUDY_JOBS=$parallel: expected a whole number >= 1" >&2; exit 2; }
queue=(  # world:preset:study:override:launcher (dubai: seeds 0-2 in <study>_dubai)
    synthetic:study_planners_core:study_planners::parallel
    synthetic:study_acquisition:study_acquisition:seed=0,1,2:serial
    synthetic:study_labelling:study_labelling::parallel
    dubai:study_planners_core:study_planners::parallel
    dubai:study_acquisition:study_acquisition::parallel
    dubai:study_labelling:study_labelling::parallel
    synthetic:study_acquisition:study_acquisition:seed=3,4:parallel
    synthetic:study_planners:study_planners:seed=0,1,2:parallel
    synthetic:study_planners:study_planners:seed=3,4:parallel
    synthetic:study_mapping:study_mapping:seed=3,4,5:parallel
    dubai:study_planners:study_planners::parallel
    dubai:study_mapping:study_mapping::parallel
    synthetic:study_robustness:study_robustness:seed=3,4,5:parallel
    dubai:study_robustness:study_robustness::parallel
)
for item in "${queue[@]}"; do
    IFS=: read -r world preset name first launcher <<<"$item"
    [[ -n "$only" && "$world" != "$only" ]] && continue
    args=()
    if [[ "$world" == synthetic ]]; then
        [[ -n "$first" ]] && args=("$first")
    else  # another world: seeds 0-2, in folders of their own
        name="${name}_${world}"
        args=("dataset=$world" "seed=0,1,2" "sweep.name=$name")
    fi
    if [[ "$launcher" == parallel && "$parallel" -gt 1 ]]; then
        # The shared stages first, one at a time with every core, so that parallel jobs never wait for
        # each other's pre-training (sweep.shared_only).
        python -m ippal.sweep -m "experiment=$preset" "${args[@]}" sweep.shared_only=true \
            || echo "warning: the shared stages of $preset ($world) failed" >&2
        args+=("hydra/launcher=joblib" "hydra.launcher.n_jobs=$parallel")
    fi
    python -m ippal.sweep -m "experiment=$preset" "${args[@]}" || echo "warning: $preset ($world) had failed jobs" >&2
    python -m ippal.report.study --collect "sweeps/$name" "docs/studies/$name"
done
python -m ippal.report.study --all docs/studies
for study in docs/studies/study_labelling*/; do  # the labelling study's cost is labelled pixels
    [[ -d "$study/jobs" ]] && python -m ippal.report.study --cost pixels "$study"
done
