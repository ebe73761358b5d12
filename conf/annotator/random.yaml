# Sparse labels at random pixels (a per-image pixel budget, default 0.625 % of the pixels: the successor
# paper's 1000 of 400 x 400); ippal.labelling.annotators.RandomPixels. The control for the informed annotators.
defaults:
  - /target/ippal.labelling.annotators.RandomPixels@_here_
  - _self_
name: random
