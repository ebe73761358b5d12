# Sampling planner: MCTS with UCT over 4 headings x step sizes; the root child with the best mean is flown.
# The paper's Potsdam steps 30/70/120/180/250 m with a 60 m footprint.
_target_: ippal.planning.mcts.MCTSPlanner
name: mcts
step_fp: [0.5, 1.17, 2.0, 3.0, 4.17]
simulations: 1000
horizon: 5
gamma: 0.99
exploration: 4.0
blocks_per_footprint: 16
