# @package _global_
# The paper's planner comparison on the default world: 7 planners x 3 seeds with MC-dropout BALD.
#   python -m ippal.sweep -m experiment=planner_grid            (one after another)
#   python -m ippal.sweep -m experiment=planner_grid hydra/launcher=joblib hydra.launcher.n_jobs=2
hydra:
  sweeper:
    params:
      planner: coverage,local_random,global_random,local,frontier,cmaes,mcts
      seed: 0,1,2
sweep:
  name: planner_grid
