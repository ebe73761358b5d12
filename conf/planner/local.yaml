# Local image-based planner (Blum et al. 2019): step toward the image edge with the most acquisition
# value per training count. The paper's Potsdam step 50 m with a 60 m footprint.
_target_: ippal.planning.local.LocalPlanner
name: local
step_fp: 0.83
edge_fp: 0.1         # edge strip width, as a fraction of the footprint
