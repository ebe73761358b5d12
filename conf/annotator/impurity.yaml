# Sparse labels on predicted class boundaries (region impurity, RIPU; the successor paper's default
# sampler), drawn from the top 5 %; ippal.labelling.annotators.ImpurityPixels.
defaults:
  - /target/ippal.labelling.annotators.ImpurityPixels@_here_
  - _self_
name: impurity
