# Local random walk (baseline): one footprint-edge direction at random per step.
_target_: ippal.planning.random_walk.LocalRandomWalk
name: local_random
step_fp: 0.83                # the paper's 50 m on Potsdam (60 m footprint)
