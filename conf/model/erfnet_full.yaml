# Full-width ERFNet with dropout 0.5 in every non-bottleneck block, as in the paper (2.06 M parameters).
defaults:
  - /target/ippal.learning.erfnet.ERFNet@_here_
  - _self_
name: erfnet_full
dropout: 0.5
