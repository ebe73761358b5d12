# Local image-based planner (Blum et al. 2019): step toward the image edge with the most acquisition
# value per training count; parameters: ippal.planning.local.LocalPlanner.
defaults:
  - /target/ippal.planning.local.LocalPlanner@_here_
  - _self_
name: local
