# Frontier planner: greedy gain S / (T + 1) over candidates along the frontier of explored space.
_target_: ippal.planning.frontier.FrontierPlanner
name: frontier
spacing_fp: 0.25             # candidate spacing along the frontier (the paper's 100 cells of 0.15 m)
blocks_per_footprint: 16     # resolution of the footprint sums (blocks per footprint side)
