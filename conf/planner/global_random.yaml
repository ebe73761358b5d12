# Global random walk (baseline): random radius in [min, max] footprints, random heading;
# parameters: ippal.planning.random_walk.GlobalRandomWalk.
defaults:
  - /target/ippal.planning.random_walk.GlobalRandomWalk@_here_
  - _self_
name: global_random
