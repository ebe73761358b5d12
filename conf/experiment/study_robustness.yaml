# @package _global_
# Robustness study (issue 12): three start corners x a pre-trained or a randomly initialised network
# (pretrain.enabled=false: model_00 is the seeded untrained network, every re-training starts from
# random weights) x coverage, CMA-ES and MCTS with bald_mc x seeds 3-5; the same evaluator in every
# job (one deterministic pass). 54 jobs (54 grid points); 48 to run after the planner study's seeds 3-4
# (its top_left, pre-trained coverage, cmaes and mcts are copied: sweep.reuse), ~3.8 h two at a time.
# Seeds 3-5, not 0-2, for the reason given in study_mapping.yaml: every job here and every job it
# copies then ran two at a time with one thread, so no comparison mixes thread counts.
#   python -m ippal.sweep -m experiment=study_robustness
#   python -m ippal.report.study --collect sweeps/study_robustness docs/studies/study_robustness
#   python -m ippal.report.study docs/studies/study_robustness
# Dubai: add `dataset=dubai seed=0,1,2 sweep.name=study_robustness_dubai` (scripts/run_studies.sh's last row;
# its top_left pre-trained jobs are copies of the dubai planner study's).
hydra:
  sweeper:
    params:
      seed: 3,4,5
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
