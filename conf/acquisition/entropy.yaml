# @package _global_
# Predictive entropy of a single deterministic pass (no Bayesian inference). Unobserved prior: the
# 0.9-quantile of the observed cells' entropy (acquisition.prior_quantile); while nothing is observed,
# or always with acquisition.prior_quantile=null, log K (the entropy of a uniform prediction) unless
# acquisition.unobserved_prior sets it.
defaults:
  - /target/ippal.acquisition.uncertainty.PredictiveEntropy@acquisition
  - _self_
acquisition:
  name: entropy
inference:
  method: deterministic
