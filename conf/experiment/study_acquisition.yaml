# @package _global_
# Acquisition study (issue 12): bald_mc, bald_ensemble, entropy, novelty and the random / uniform
# controls x CMA-ES and MCTS x seeds 0-4, with coverage once per seed (bald_mc: its lawnmower ignores
# the acquisition) as the reference of every acquisition. Every job's test set is predicted the same
# way (one deterministic pass of the first member; for bald_ensemble that is the first of its 4
# networks, which are pre-trained and re-trained as an ensemble). 65 jobs (90 grid points, 25
# excluded), about 5.4 h at ~5 min/job, more for bald_ensemble (it trains 4 networks; not measured).
# Seeds 0-2 run before seeds 3-4.
#   python -m ippal.sweep -m experiment=study_acquisition
#   python -m ippal.report.study --collect sweeps/study_acquisition docs/studies/study_acquisition
#   python -m ippal.report.study docs/studies/study_acquisition
# Dubai: add `dataset=dubai seed=0,1,2 sweep.name=study_acquisition_dubai`.
hydra:
  sweeper:
    params:
      seed: 0,1,2,3,4
      planner: coverage,cmaes,mcts
      acquisition: bald_mc,bald_ensemble,entropy,novelty,random,uniform
sweep:
  name: study_acquisition
  keep_maps: false   # hundreds of jobs on one disk: results, pictures and models stay, the .npy maps go
  exclude:
    - {planner.name: coverage, acquisition.name: [bald_ensemble, entropy, novelty, random, uniform]}
evaluation:
  inference:
    method: deterministic
pretrain:
  seed: ${seed}   # each seed its own pre-trained network, so the intervals cover the pre-training draw too
