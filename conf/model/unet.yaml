# A small U-Net with channel dropout (MC dropout) in the deeper encoder, bottleneck and decoder: the CPU
# default. At 64 px and 0.5 m/px its skip connections keep small objects (cars) that ERFNet's skip-less
# 1/8 bottleneck loses (docs/learning.md).
_target_: ippal.learning.unet.UNet
name: unet
base: 16
dropout: 0.5
ensemble_size: 1
