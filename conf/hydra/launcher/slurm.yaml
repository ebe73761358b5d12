# Slurm through Hydra's submitit launcher (pip install -e '.[sweep]'): one array job per sweep.
# Adapt partition, time and resources to your cluster. MLflow: point tracking.uri at a server that
# the compute nodes reach (an `mlflow server` with a database backend), see docs/sweeps.md.
defaults:
  - submitit_slurm
timeout_min: 240
cpus_per_task: 8
gpus_per_node: 1
tasks_per_node: 1
mem_gb: 32
nodes: 1
partition: null
array_parallelism: 32
setup: ["source .venv/bin/activate"]
