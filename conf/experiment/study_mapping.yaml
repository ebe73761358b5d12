# @package _global_
# Mapping study (issue 12): the informed map prior (re-fusing earlier images with the current model
# before each mission) on / off x the continuous sensor stream off / 1 Hz (images between waypoints
# mapped, not kept for training; 1 Hz as in docs/benchmarks.md) x frontier, CMA-ES and MCTS with
# bald_mc x seeds 0-2; the same evaluator in every job (one deterministic pass of the first member).
# 36 jobs (36 grid points), about 3 h at ~5 min/job (the sensor stream makes missions slower; not measured).
#   python -m ippal.sweep -m experiment=study_mapping
#   python -m ippal.report.study --collect sweeps/study_mapping docs/studies/study_mapping
#   python -m ippal.report.study docs/studies/study_mapping
# Dubai: add `dataset=dubai sweep.name=study_mapping_dubai`.
hydra:
  sweeper:
    params:
      seed: 0,1,2
      planner: frontier,cmaes,mcts
      mapping.informed_prior: true,false
      mapping.sensor_rate_hz: 0,1
sweep:
  name: study_mapping
  keep_maps: false   # hundreds of jobs on one disk: results, pictures and models stay, the .npy maps go
evaluation:
  inference:
    method: deterministic
pretrain:
  seed: ${seed}   # each seed its own pre-trained network, so the intervals cover the pre-training draw too
