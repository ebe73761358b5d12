# @package _global_
# Control: i.i.d. exponential per-pixel scores with the mean of this mission's BALD so far (MC dropout,
# as bald_mc), no location information. The scale matches BALD so that the unobserved prior (a quantile
# of the observed cells, acquisition.prior_quantile, or the fixed unobserved_prior) means the same
# as for bald_mc; a planner that does as well with it as with BALD gains nothing from where BALD is high.
defaults:
  - /target/ippal.acquisition.controls.RandomScore@acquisition
  - _self_
acquisition:
  name: random
