# @package _global_
# BALD mutual information from MC dropout (the paper's flagship acquisition).
# Unobserved prior: the 0.9-quantile of the mapped BALD over the observed cells at each decision
# (acquisition.prior_quantile, the default), on the network's own scale (mapped BALD is 0.006-0.012
# nats for the default network); unobserved_prior is used only while nothing is observed, or always
# with acquisition.prior_quantile=null (the fixed prior of the paper's code, ~100x the mapped BALD).
defaults:
  - /target/ippal.acquisition.uncertainty.BALD@acquisition
  - _self_
acquisition:
  name: bald_mc
  unobserved_prior: 0.1     # uncertainty assumed in cells never observed
