# Dense labels: every pixel of every collected image (the paper's labelling); ippal.labelling.annotators.DenseAnnotator.
defaults:
  - /target/ippal.labelling.annotators.DenseAnnotator@_here_
  - _self_
name: dense
