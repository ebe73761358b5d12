# Optimisation planner: greedy lattice path of `horizon` poses refined by CMA-ES; the first pose is flown.
# Parameters and their defaults: the constructor of ippal.planning.cmaes_planner.CMAESPlanner.
defaults:
  - /target/ippal.planning.cmaes_planner.CMAESPlanner@_here_
  - _self_
name: cmaes
