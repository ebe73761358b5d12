# Ray through Hydra's ray launcher (pip install -e '.[ray]'), on an existing cluster (`ray start`).
# Every job needs the project installed on the workers and a reachable MLflow server (tracking.uri).
defaults:
  - ray
ray:
  init:
    address: auto
  remote:
    num_cpus: 4
    num_gpus: 1
