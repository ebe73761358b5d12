# Slurm through Hydra's submitit launcher (pip install -e '.[sweep]'): one array job per sweep, one
# array task per job. Not run here (no Slurm where this was built): tests/test_sweep.py checks the
# sbatch script it writes. The keys to adapt (docs/sweeps.md#slurm), e.g. hydra.launcher.partition=gpu:
#   partition, account, qos, timeout_min, cpus_per_task, gpus_per_node, mem_gb, array_parallelism,
#   setup; any other sbatch option: +hydra.launcher.additional_parameters.<option>=<value>.
# Jobs run with the Python that started the sweep (its path must exist on the compute nodes) in the
# folder it was started from; MLflow: tracking.uri at a server the compute nodes reach.
defaults:
  - submitit_slurm
partition: null               # the cluster's default partition
timeout_min: 240              # per job; a job killed at its limit runs again (from its start) on re-submission
cpus_per_task: 8
gpus_per_node: 1              # 0 on a CPU partition
mem_gb: 32
array_parallelism: 32         # array tasks running at once
setup:                        # shell lines before each job (module load ..., exports)
  - source .venv/bin/activate
