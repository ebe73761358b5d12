# @package _global_
# BALD from a deep ensemble of independently initialised networks (each trained from its own
# pre-trained member); costs ensemble_size x the training time. Unobserved prior as bald_mc: the
# 0.9-quantile of the observed cells (acquisition.prior_quantile), unobserved_prior while nothing is
# observed or with acquisition.prior_quantile=null.
defaults:
  - /target/ippal.acquisition.uncertainty.BALD@acquisition
  - _self_
acquisition:
  name: bald_ensemble
  unobserved_prior: 0.1
inference:
  method: ensemble
model:
  ensemble_size: 4
