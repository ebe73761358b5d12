# @package _global_
# Labelling study (issue 13): dense labels vs sparse ones (0.625 % of each image's pixels) chosen at
# random, by uncertainty, by region impurity (RIPU-style) or by superpixels (SLIC), each sparse annotator
# with and without pseudo labels from the terrain map, with the flagship planner (CMA-ES) and coverage,
# seeds 0-2. Dense + pseudo labels is excluded (with every pixel labelled there is nothing left to
# pseudo-label). One evaluator for every job (a deterministic pass of the first member), each seed its
# own pre-trained network. 54 jobs (60 grid points, 6 excluded), ~8 min/job on 2 cores. Seed varies
# slowest, so each seed's comparisons complete before the next seed starts, and every job of the study is
# one sweep: each seed's jobs come from one platform (sweep.other_platforms=seed), so every pair the
# targets need (sparse vs dense, uncertainty vs random, each annotator with and without pseudo labels)
# exists. Each job's plots and MLflow curves are against labelled pixels (evaluation.cost_axis: pixels,
# which needs every labelled set to record its label cost), so the 6 dense-label jobs are not the planner
# study's CMA-ES and coverage jobs (part 1 of that study ran before label costs were recorded) and run
# here. The job folders name the annotator (the default folder name does not).
#   python -m ippal.sweep -m experiment=study_labelling
#   python -m ippal.report.study --collect sweeps/study_labelling docs/studies/study_labelling
#   python -m ippal.report.study --cost pixels docs/studies/study_labelling
# Dubai: add `dataset=dubai seed=0,1,2 sweep.name=study_labelling_dubai` to the sweep.
hydra:
  sweeper:
    params:
      seed: 0,1,2
      planner: cmaes,coverage
      annotator: dense,random,uncertainty,impurity,superpixels
      labelling.pseudo_labels.enabled: false,true
  sweep:
    subdir: ${hydra.job.num}-${planner.name}-${acquisition.name}-${annotator.name}-${dataset.name}-s${seed}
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
