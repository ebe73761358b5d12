# @package _global_
# Predictive entropy of a single deterministic pass (no Bayesian inference).
acquisition:
  _target_: ippal.acquisition.uncertainty.PredictiveEntropy
  name: entropy
  unobserved_prior: null    # null: log K, the entropy of a uniform prediction
inference:
  method: deterministic
