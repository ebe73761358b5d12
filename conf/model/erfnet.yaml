# ERFNet (Romera et al. 2017) with MC dropout; width 0.5 keeps the CPU default fast
# (conf/model/erfnet_full.yaml is the paper-scale network).
_target_: ippal.learning.erfnet.ERFNet
name: erfnet
width: 0.5
dropout: 0.3            # Dropout2d rate p; also enters the weight decay (1 - p) / (2 N)
decoder_dropout: true
ensemble_size: 1
