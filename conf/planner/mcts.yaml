# Sampling planner: MCTS with UCT over 4 headings x step sizes; the root child with the best mean is flown.
# Parameters: ippal.planning.mcts.MCTSPlanner.
defaults:
  - /target/ippal.planning.mcts.MCTSPlanner@_here_
  - _self_
name: mcts
