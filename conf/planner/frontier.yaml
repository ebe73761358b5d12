# Frontier planner: greedy gain S / (T + 1) over candidates along the frontier of explored space;
# parameters: ippal.planning.frontier.FrontierPlanner.
defaults:
  - /target/ippal.planning.frontier.FrontierPlanner@_here_
  - _self_
name: frontier
