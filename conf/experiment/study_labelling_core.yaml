# @package _global_
# Labelling study, part 1 of 2 (issue 13): the jobs that decide its targets first. Dense labels vs
# sparse ones chosen at random or by uncertainty (0.625 % of each image's pixels), with and without
# pseudo labels from the terrain map, with the flagship planner (CMA-ES) and coverage, seeds 0-2.
# Dense + pseudo labels is excluded (with every pixel labelled there is nothing left to pseudo-label).
# One evaluator for every job (a deterministic pass of the first member), each seed its own pre-trained
# network. 30 jobs (36 grid points, 6 excluded), ~8 min/job on 2 cores; the 6 dense-label jobs are the
# planner study's CMA-ES and coverage jobs config for config, so a sweep beside that study copies them
# (sweep.reuse) and runs 24. Each job's own plots keep the image axis (evaluation.cost_axis left at
# images, so that the dense jobs stay those jobs); the study report is against labelled pixels. Part 2
# (experiment=study_labelling, the same sweep folder) adds the impurity and superpixel annotators.
#   python -m ippal.sweep -m experiment=study_labelling_core
#   python -m ippal.sweep -m experiment=study_labelling
#   python -m ippal.report.study --collect sweeps/study_labelling docs/studies/study_labelling
#   python -m ippal.report.study --cost pixels docs/studies/study_labelling
# Dubai: add `dataset=dubai sweep.name=study_labelling_dubai` to both sweeps.
hydra:
  sweeper:
    params:
      seed: 0,1,2
      planner: cmaes,coverage
      annotator: dense,random,uncertainty
      labelling.pseudo_labels.enabled: false,true
sweep:
  name: study_labelling
  exclude:
    - {annotator.name: dense, labelling.pseudo_labels.enabled: [true]}
evaluation:
  inference:
    method: deterministic
pretrain:
  seed: ${seed}
