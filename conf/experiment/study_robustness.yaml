# @package _global_
# Robustness study (issue 12): three start corners x a pre-trained or a randomly initialised network
# (pretrain.enabled=false: model_00 is the seeded untrained network, every re-training starts from
# random weights) x coverage, CMA-ES and MCTS with bald_mc x seeds 0-2; the same evaluator in every
# job (one deterministic pass). 54 jobs (54 grid points), about 4.5 h at ~5 min/job.
#   python -m ippal.sweep -m experiment=study_robustness
#   python -m ippal.report.study --collect sweeps/study_robustness docs/studies/study_robustness
#   python -m ippal.report.study docs/studies/study_robustness
# Dubai: add `dataset=dubai sweep.name=study_robustness_dubai`.
hydra:
  sweeper:
    params:
      seed: 0,1,2
      planner: coverage,cmaes,mcts
      mission.start: top_left,top_right,bottom_right
      pretrain.enabled: true,false
sweep:
  name: study_robustness
  keep_maps: false   # hundreds of jobs on one disk: results, pictures and models stay, the .npy maps go
evaluation:
  inference:
    method: deterministic
pretrain:
  seed: ${seed}   # each seed its own pre-trained network, so the intervals cover the pre-training draw too
