# Primary config of the sweep runner (python -m ippal.sweep -m ...): the experiment config plus the
# `sweep` section (ippal.schema.SweepSection holds its defaults) and the Hydra settings DVC must not
# see (${hydra:...} cannot be composed by `dvc exp run`).
defaults:
  - config
  - override schema: sweep     # the experiment's tree plus `sweep`
  - _self_

tracking:
  experiment: ${sweep.name}     # one MLflow experiment per study

hydra:
  run:
    dir: sweeps/${sweep.name}/single
  sweep:
    dir: sweeps/${sweep.name}
    subdir: ${hydra.job.num}-${planner.name}-${acquisition.name}-${dataset.name}-s${seed}
  job:
    chdir: false
  callbacks:
    ippal:
      _target_: ippal.sweep.SweepCallback
      tracking: ${sweep.tracking}
      port: ${sweep.port}
