# @package _global_
# BALD mutual information from MC dropout (the paper's flagship acquisition).
acquisition:
  _target_: ippal.acquisition.uncertainty.BALD
  name: bald_mc
  unobserved_prior: 0.1     # uncertainty assumed in cells never observed
inference:
  method: mc_dropout
  samples: 8
