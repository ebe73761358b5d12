# @package _global_
# The paper-scale run of the GPU check (benchmarks/gpu_check.sh): the paper's camera (400 x 400 px
# from 30 m, a 60 m footprint) over synthetic worlds at 0.15 m/px (360 m, 6 x 6 footprints), the
# full-width ERFNet with p = 0.5, 50 MC samples, BALD with CMA-ES, 0.15 m map cells, the paper's
# 1800 s missions; two missions. Training is cut to a few hundred steps and the sets to a few hundred
# images: the check is about the GPU path (finite results, images/s), not accuracy. Needs CUDA
# (train.accelerator: gpu, inference.device: cuda); the check's --device cpu --small overrides
# shrink it for a CPU dry run.
defaults:
  - override /model: erfnet_full
dataset:
  world:
    synthetic: {size_px: [2400, 2400], gsd_m: 0.15}
  holdout:
    synthetic: {size_px: [2400, 2400], gsd_m: 0.15}
  pretrain:
    synthetic: {size_px: [2400, 2400], gsd_m: 0.15}
  sets:
    pretrain: 256
    pretrain_val: 32
    val: 32
    test: 64
uav:
  camera:
    altitude_m: 30.0
    resolution_px: [400, 400]
num_missions: 2
mission:
  budget_s: 1800.0
inference:
  samples: 50
  chunk_size: 100
  device: cuda
mapping:
  cell_m: 0.15
pretrain:
  train:
    batch_size: 8
    max_steps: 150
    val_every_steps: 50
    lr: 0.0005
    accelerator: gpu
    precision: 16-mixed
train:
  max_steps: 60
  val_every_steps: 30
  lr: 0.0005
  accelerator: gpu
  precision: 16-mixed
tracking:
  enabled: false
