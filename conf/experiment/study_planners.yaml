# @package _global_
# Planner study, part 2 of 2 (issue 12): the rest of the grid, seven planners x bald_mc / random /
# uniform x seeds 0-4, into the same sweep folder as part 1 (experiment=study_planners_core, run it
# first: its 21 jobs are excluded here, so each job runs once). The planners whose path ignores the
# acquisition (coverage, local_random, global_random: lawnmower and random walks) run with bald_mc
# only; with the fixed evaluator (one deterministic pass of the first member) their other
# acquisitions would repeat the same job. 54 jobs (105 grid points, 30 + 21 excluded), about 4.5 h at
# ~5 min/job; with part 1, 75 jobs, about 6.3 h. Seeds 0-2 of every planner run before seeds 3-4.
#   python -m ippal.sweep -m experiment=study_planners_core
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
    - {planner.name: [coverage, cmaes, mcts], seed: [0, 1, 2]}  # part 1 (study_planners_core) ran them
evaluation:
  inference:
    method: deterministic
pretrain:
  seed: ${seed}   # each seed its own pre-trained network, so the intervals cover the pre-training draw too
