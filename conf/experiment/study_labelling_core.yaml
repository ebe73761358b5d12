# @package _global_
# Labelling study, part 1 of 2 (issue 13): the jobs that decide its targets first. Dense labels vs
# sparse ones chosen at random or by uncertainty (0.625 % of each image's pixels), with and without
# pseudo labels from the terrain map, with the flagship planner (CMA-ES) and coverage, seeds 0-2.
# Dense + pseudo labels is excluded (with every pixel labelled there is nothing left to pseudo-label).
# One evaluator for every job (a deterministic pass of the first member), each seed its own pre-trained
# network. 30 jobs (36 grid points, 6 excluded), ~8 min/job on 2 cores. Each job's plots and MLflow
# curves are against labelled pixels (evaluation.cost_axis: pixels, which needs every labelled set to
# record its label cost), so the 6 dense-label jobs are not the planner study's CMA-ES and coverage jobs
# (part 1 of that study ran before label costs were recorded) and run here: the targets need their
# pixels. Part 2 (experiment=study_labelling, the same sweep folder) adds the impurity and superpixel
# annotators.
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
      annotator: dense,random,uncertainty
      labelling.pseudo_labels.enabled: false,true
sweep:
  name: study_labelling
  keep_maps: false   # hundreds of jobs on one disk: results, pictures and models stay, the .npy maps go
  exclude:
    - {annotator.name: dense, labelling.pseudo_labels.enabled: [true]}
evaluation:
  inference:
    method: deterministic
  cost_axis: pixels
pretrain:
  seed: ${seed}
