# Ray through Hydra's ray launcher (pip install -e '.[ray]'), on a running cluster (`ray start`), see
# docs/sweeps.md#ray. Every job needs the project importable on the workers (installed, or PYTHONPATH
# exported before `ray start`), a shared file system for sweeps/, and one MLflow server (tracking.uri).
defaults:
  - ray
ray:
  init:
    address: auto               # the cluster this node belongs to; or hydra.launcher.ray.init.address=HOST:PORT
    # The launcher adds object_store_memory=75 MB unless the key is set, and ray.init() refuses any
    # value when it connects to an existing cluster ("object_store_memory must not be provided"):
    # null keeps it out. Size the object store with `ray start --object-store-memory`.
    object_store_memory: null
  remote:                       # what a job reserves on a node (Ray starts it where that is free)
    num_cpus: 4
    num_gpus: 0                 # a GPU per job: hydra.launcher.ray.remote.num_gpus=1 (only GPU nodes then)
