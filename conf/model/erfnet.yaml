# ERFNet (Romera et al. 2017) with MC dropout; width 0.5 keeps the CPU default fast
# (conf/model/erfnet_full.yaml is the paper-scale network). Parameters: ippal.learning.erfnet.ERFNet.
defaults:
  - /target/ippal.learning.erfnet.ERFNet@_here_
  - _self_
name: erfnet
width: 0.5
