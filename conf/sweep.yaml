# Primary config of the sweep runner (python -m ippal.sweep -m ...): the experiment config plus the
# `sweep` section (ippal.schema.SweepSection holds its defaults) and the Hydra settings DVC must not
# see (${hydra:...} cannot be composed by `dvc exp run`).
defaults:
  - sweep_folders              # the job folders' names: before the experiment, so that a preset can name more
  - config
  - override schema: sweep     # the experiment's tree plus `sweep`
  - _self_

tracking:
  experiment: ${sweep.name}     # one MLflow experiment per study

hydra:
  # Absolute (the folder the sweep was started from): a launcher's worker runs a job in whatever folder
  # it was started in (a Ray worker: where `ray start` ran), and Hydra makes the job folder from this.
  run:
    dir: ${hydra.runtime.cwd}/sweeps/${sweep.name}/single
  sweep:
    dir: ${hydra.runtime.cwd}/sweeps/${sweep.name}
  job:
    chdir: false
  callbacks:
    ippal:
      _target_: ippal.sweep.SweepCallback
      tracking: ${sweep.tracking}
      port: ${sweep.port}
  # Job output: ippal's messages (level $IPPAL_LOG_LEVEL, default INFO, set by the job) and other
  # libraries' warnings, on the console (stderr; #N is the job number of Hydra's "#N : overrides"
  # launch lines) and in <job folder>/sweep.log.
  job_logging:
    formatters:
      console:
        (): ippal.core.logs.ConsoleFormatter   # "warning: ", "error: " before other levels' messages
        fmt: "[%(asctime)s #${oc.select:hydra.job.num,0}] %(levelprefix)s%(message)s"
        datefmt: "%H:%M:%S"
      file:
        format: "[%(asctime)s][%(name)s][%(levelname)s] %(message)s"
    handlers:
      console:
        formatter: console
        stream: ext://sys.stderr
      file:
        formatter: file
    root:
      level: WARNING
