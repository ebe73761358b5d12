# Lawnmower coverage (baseline); parameters: ippal.planning.coverage.CoveragePlanner.
defaults:
  - /target/ippal.planning.coverage.CoveragePlanner@_here_
  - _self_
name: coverage
