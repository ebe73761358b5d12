# @package _global_
# Labelling study (issue 13): dense labels vs sparse ones (random / uncertainty / impurity /
# superpixels, 0.625 % of each image's pixels) with and without pseudo labels from the terrain map,
# with the flagship planner (CMA-ES) and coverage, seeds 0-2. Dense + pseudo labels is excluded (with
# every pixel labelled there is nothing left to pseudo-label). One evaluator for every job (a
# deterministic pass of the first member), each seed its own pre-trained network. 54 jobs (60 grid
# points, 6 excluded), ~8 min/job on 2 cores; the 6 dense-label jobs are the planner study's CMA-ES and
# coverage jobs config for config, so a sweep beside that study copies them (sweep.reuse) and runs 48.
# Each job's own plots keep the image axis (evaluation.cost_axis left at images, so that the dense jobs
# stay those jobs); the study report is against labelled pixels:
#   python -m ippal.sweep -m experiment=study_labelling
#   python -m ippal.report.study --collect sweeps/study_labelling docs/studies/study_labelling
#   python -m ippal.report.study --cost pixels docs/studies/study_labelling
# Dubai: add `dataset=dubai sweep.name=study_labelling_dubai`.
hydra:
  sweeper:
    params:
      seed: 0,1,2
      planner: cmaes,coverage
      annotator: dense,random,uncertainty,impurity,superpixels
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
