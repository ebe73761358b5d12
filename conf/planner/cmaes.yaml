# Optimisation planner: greedy lattice path of `horizon` poses refined by CMA-ES; the first pose is flown.
# The paper's Potsdam lattice 40 m and sigma 30 m with a 60 m footprint.
_target_: ippal.planning.cmaes_planner.CMAESPlanner
name: cmaes
horizon: 5
lattice_fp: 0.67
sigma_fp: 0.5
popsize: 12
maxiter: 45
blocks_per_footprint: 16
