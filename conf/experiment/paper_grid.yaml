# @package _global_
# The paper's full grid: 7 planners x 4 acquisition functions x 3 seeds (84 experiments) on the
# default world. Add datasets with `dataset=synthetic,dubai,potsdam` (Potsdam: your download).
# Meant for a cluster: hydra/launcher=slurm (conf/hydra/launcher/slurm.yaml) or ray_cluster.
hydra:
  sweeper:
    params:
      planner: coverage,local_random,global_random,local,frontier,cmaes,mcts
      acquisition: bald_mc,bald_ensemble,entropy,novelty
      seed: 0,1,2
sweep:
  name: paper_grid
