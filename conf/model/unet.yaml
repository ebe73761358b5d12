# A small U-Net with channel dropout (MC dropout) in the deeper encoder, bottleneck and decoder: the CPU
# default. At 64 px and 0.5 m/px its skip connections keep small objects (cars) that ERFNet's skip-less
# 1/8 bottleneck loses (docs/learning.md). Parameters: ippal.learning.unet.UNet.
defaults:
  - /target/ippal.learning.unet.UNet@_here_
  - _self_
name: unet
dropout: 0.5
