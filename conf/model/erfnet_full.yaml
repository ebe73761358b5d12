# Full-width ERFNet with dropout 0.5 in every non-bottleneck block, as in the paper (2.06 M parameters).
_target_: ippal.learning.erfnet.ERFNet
name: erfnet_full
width: 1.0
dropout: 0.5
decoder_dropout: true
ensemble_size: 1
