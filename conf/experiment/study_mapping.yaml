# @package _global_
# Mapping study (issue 12): the informed map prior (re-fusing earlier images with the current model
# before each mission) on / off x the continuous sensor stream off / 1 Hz (images between waypoints
# mapped, not kept for training; 1 Hz as in docs/benchmarks.md) x frontier, CMA-ES and MCTS with
# bald_mc x seeds 3-5; the same evaluator in every job (one deterministic pass of the first member).
# 36 jobs (36 grid points); 30 to run after the planner study's seeds 3-4 (its frontier, cmaes and mcts
# with bald_mc, informed prior on, no sensor stream, are copied: sweep.reuse), ~2.4 h two at a time.
# Seeds 3-5, not 0-2: seeds 0-2 would copy jobs of the planner study that ran one at a time with two
# threads, so the whole study would have to run one at a time too (a CPU result repeats bit for bit
# only at its thread count, and C2 pairs prior on with prior off per seed); seeds 3-5 copy jobs that ran
# two at a time with one thread, as this study's own jobs do (scripts/run_studies.sh).
#   python -m ippal.sweep -m experiment=study_mapping
#   python -m ippal.report.study --collect sweeps/study_mapping docs/studies/study_mapping
#   python -m ippal.report.study docs/studies/study_mapping
# Dubai: add `dataset=dubai seed=0,1,2 sweep.name=study_mapping_dubai` (its planner study's seeds).
hydra:
  sweeper:
    params:
      seed: 3,4,5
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
