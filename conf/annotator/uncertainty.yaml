# Sparse labels at the most uncertain pixels of the mission's prediction (entropy by default; score:
# acquisition ranks by the mission's acquisition score), drawn from the top 5 %;
# ippal.labelling.annotators.UncertainPixels.
defaults:
  - /target/ippal.labelling.annotators.UncertainPixels@_here_
  - _self_
name: uncertainty
