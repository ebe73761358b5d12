# @package _global_
# Labelling study, part 2 of 2 (issue 13): the region annotators, impurity (RIPU-style) and superpixels
# (SLIC), 0.625 % of each image's pixels, with and without pseudo labels from the terrain map, with
# CMA-ES and coverage, seeds 0-2, into the same sweep folder as part 1 (experiment=study_labelling_core:
# dense, random and uncertainty; run it first). One evaluator for every job (a deterministic pass of the
# first member), each seed its own pre-trained network. 24 jobs (24 grid points), ~8 min/job on 2 cores;
# with part 1, 54 jobs. The study report is against labelled pixels:
#   python -m ippal.sweep -m experiment=study_labelling_core
#   python -m ippal.sweep -m experiment=study_labelling
#   python -m ippal.report.study --collect sweeps/study_labelling docs/studies/study_labelling
#   python -m ippal.report.study --cost pixels docs/studies/study_labelling
# Dubai: add `dataset=dubai seed=0,1,2 sweep.name=study_labelling_dubai` to both sweeps.
hydra:
  sweeper:
    params:
      seed: 0,1,2
      planner: cmaes,coverage
      annotator: impurity,superpixels
      labelling.pseudo_labels.enabled: false,true
sweep:
  name: study_labelling
  keep_maps: false   # hundreds of jobs on one disk: results, pictures and models stay, the .npy maps go
evaluation:
  inference:
    method: deterministic
  cost_axis: pixels   # each job's plots and MLflow curves against labelled pixels, as in part 1
pretrain:
  seed: ${seed}
