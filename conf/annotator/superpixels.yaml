# Sparse labels as whole SLIC superpixels (about 16 px each), most uncertain first, within the pixel
# budget; one click (one class) per superpixel; ippal.labelling.annotators.Superpixels.
defaults:
  - /target/ippal.labelling.annotators.Superpixels@_here_
  - _self_
name: superpixels
