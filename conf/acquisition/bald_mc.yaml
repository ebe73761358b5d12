# @package _global_
# BALD mutual information from MC dropout (the paper's flagship acquisition).
defaults:
  - /target/ippal.acquisition.uncertainty.BALD@acquisition
  - _self_
acquisition:
  name: bald_mc
  unobserved_prior: 0.1     # uncertainty assumed in cells never observed
