# @package _global_
# Paper scale on ISPRS Potsdam (your download, $IPPAL_POTSDAM): 400 px images from 30 m, full-width
# ERFNet with p = 0.5, 50 MC samples, 1800 s missions. Needs a GPU (train.accelerator: gpu).
defaults:
  - override /dataset: potsdam
  - override /model: erfnet_full
mission:
  budget_s: 1800.0
inference:
  samples: 50
  chunk_size: 100
  device: auto
mapping:
  cell_m: 0.15
pretrain:
  train:
    batch_size: 8
    max_steps: 20000
    val_every_steps: 500
    patience: 8
    lr: 0.0005
    accelerator: gpu
    precision: 16-mixed
train:
  max_steps: 5000
  val_every_steps: 250
  patience: 6
  lr: 0.0005
  accelerator: gpu
  precision: 16-mixed
