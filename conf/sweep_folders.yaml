# @package _global_
# The name of a sweep job's folder under sweeps/<sweep.name>/ (conf/sweep.yaml composes this before the
# experiment, so a preset that varies more factors can name them, e.g. conf/experiment/study_labelling.yaml).
# The job number makes names unique within one sweep; the factors make them readable.
hydra:
  sweep:
    subdir: ${hydra.job.num}-${planner.name}-${acquisition.name}-${dataset.name}-s${seed}
