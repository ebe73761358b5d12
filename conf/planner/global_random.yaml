# Global random walk (baseline): random radius in [min, max] footprints, random heading.
_target_: ippal.planning.random_walk.GlobalRandomWalk
name: global_random
min_radius_fp: 0.5           # the paper's 30 m on Potsdam
max_radius_fp: 1.5           # the paper's 90 m
max_tries: 1000
