# Lawnmower coverage (baseline). Lengths in footprints (the camera footprint side at flight altitude):
# the paper's Potsdam steps 30/50/70 m with a 60 m footprint.
_target_: ippal.planning.coverage.CoveragePlanner
name: coverage
step_fp: [0.5, 0.83, 1.17]   # mission m uses step_fp[m % 3]
alternate: true              # odd missions sweep columns instead of rows
