# Local random walk (baseline): one footprint-edge direction at random per step;
# parameters: ippal.planning.random_walk.LocalRandomWalk.
defaults:
  - /target/ippal.planning.random_walk.LocalRandomWalk@_here_
  - _self_
name: local_random
