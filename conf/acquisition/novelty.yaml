# @package _global_
# Representation novelty: mean cosine distance of encoder features to their k nearest training
# features (Blum et al. 2019); deterministic inference. Parameters: ippal.acquisition.novelty.Novelty.
# Unobserved prior: the 0.9-quantile of the observed cells' novelty (acquisition.prior_quantile);
# unobserved_prior (0.7) while nothing is observed, or always with acquisition.prior_quantile=null.
defaults:
  - /target/ippal.acquisition.novelty.Novelty@acquisition
  - _self_
acquisition:
  name: novelty
  unobserved_prior: 0.7
inference:
  method: deterministic
