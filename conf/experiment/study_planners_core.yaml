# @package _global_
# Planner study, part 1 of 2 (issue 12): the decisive jobs first. Coverage, CMA-ES and MCTS x
# bald_mc / random / uniform x seeds 0-2. Every job's test set is predicted the same way (one
# deterministic pass of the first member), so differences come from the images collected, not from
# the evaluator. Coverage's lawnmower ignores the acquisition (and, with this fixed evaluator, so do its
# results): it runs with bald_mc only and the report takes it as the reference of every acquisition.
# 21 jobs (27 grid points, 6 excluded), about 1.75 h at ~5 min/job. The seed varies slowest, so
# seed 0 of every group finishes first.
#   python -m ippal.sweep -m experiment=study_planners_core      # then the whole grid, the same sweep folder
#                                                                # (it copies these 21 jobs):
#   python -m ippal.sweep -m experiment=study_planners
#   python -m ippal.report.study --collect sweeps/study_planners docs/studies/study_planners
#   python -m ippal.report.study docs/studies/study_planners     # the report from the committed records
# Dubai: add `dataset=dubai seed=0,1,2 sweep.name=study_planners_dubai` to both sweeps and collect into
# docs/studies/study_planners_dubai.
hydra:
  sweeper:
    params:
      seed: 0,1,2
      planner: coverage,cmaes,mcts
      acquisition: bald_mc,random,uniform
sweep:
  name: study_planners
  keep_maps: false   # hundreds of jobs on one disk: results, pictures and models stay, the .npy maps go
  exclude:
    - {planner.name: coverage, acquisition.name: [random, uniform]}
evaluation:
  inference:
    method: deterministic
pretrain:
  seed: ${seed}   # each seed its own pre-trained network, so the intervals cover the pre-training draw too
