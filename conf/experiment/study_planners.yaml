# @package _global_
# Planner study, the whole grid (issue 12): seven planners x bald_mc / random / uniform x seeds 0-4,
# into the same sweep folder as its decisive part (experiment=study_planners_core: coverage, CMA-ES and
# MCTS at seeds 0-2, C1 first). The planners whose path ignores the acquisition (coverage, local_random,
# global_random: lawnmower and random walks) run with bald_mc only; with the fixed evaluator (one
# deterministic pass of the first member) their other acquisitions would repeat the same job.
# 75 jobs (105 grid points, 30 excluded), about 6.3 h at ~5 min/job; after part 1 its 21 jobs are
# copied, not run again (sweep.reuse finds them under their part-1 folder names), so 54 run. The grid
# holds part 1's jobs (it excluded them until 2026-12-24) so that every seed of the study can be one
# platform's: a seed whose part-1 jobs were made on another CPU runs them again beside the rest
# (sweep.other_platforms=seed), and its comparisons pair (a report pairs jobs of one platform only).
# Seeds 0-2 of every planner run before seeds 3-4.
#   python -m ippal.sweep -m experiment=study_planners_core     # optional: C1's jobs first
#   python -m ippal.sweep -m experiment=study_planners
#   python -m ippal.report.study --collect sweeps/study_planners docs/studies/study_planners
#   python -m ippal.report.study docs/studies/study_planners
# Dubai: add `dataset=dubai seed=0,1,2 sweep.name=study_planners_dubai` to both sweeps.
hydra:
  sweeper:
    params:
      seed: 0,1,2,3,4
      planner: coverage,cmaes,mcts,frontier,local,local_random,global_random
      acquisition: bald_mc,random,uniform
sweep:
  name: study_planners
  keep_maps: false   # hundreds of jobs on one disk: results, pictures and models stay, the .npy maps go
  exclude:
    - {planner.name: [coverage, local_random, global_random], acquisition.name: [random, uniform]}
evaluation:
  inference:
    method: deterministic
pretrain:
  seed: ${seed}   # each seed its own pre-trained network, so the intervals cover the pre-training draw too
