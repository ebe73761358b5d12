# @package _global_
# Control: the same score (acquisition.value, on BALD's scale) for every pixel, from a single
# deterministic pass: only the training counts T and the unobserved prior steer the planner. With the
# default quantile prior unobserved cells count as much as observed ones (the 0.9-quantile of a
# constant); with acquisition.prior_quantile=null they count unobserved_prior (0.1, 10x value).
defaults:
  - /target/ippal.acquisition.controls.UniformScore@acquisition
  - _self_
acquisition:
  name: uniform
inference:
  method: deterministic
