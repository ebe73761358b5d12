# @package _global_
# Predictive entropy of a single deterministic pass (no Bayesian inference); the unobserved prior is
# log K (the entropy of a uniform prediction) unless acquisition.unobserved_prior sets it.
defaults:
  - /target/ippal.acquisition.uncertainty.PredictiveEntropy@acquisition
  - _self_
acquisition:
  name: entropy
inference:
  method: deterministic
