# @package _global_
# A tiny experiment for tests and demos: small worlds, 32 px images, a few training steps, 2 missions.
# About a minute through `dvc repro`; the models learn almost nothing (use it to check the machinery).
dataset:
  world:
    synthetic: {size_px: [320, 320]}
  holdout:
    synthetic: {size_px: [320, 320]}
  pretrain:
    synthetic: {size_px: [320, 320]}
  sets:
    pretrain: 24
    pretrain_val: 8
    val: 8
    test: 12
    val_fraction: 0.4
    pretrain_val_fraction: 0.4
uav:
  camera:
    resolution_px: [32, 32]
model:
  base: 8
pretrain:
  train:
    max_steps: 20
    val_every_steps: 10
    batch_size: 8
train:
  max_steps: 10
  val_every_steps: 5
inference:
  samples: 3
num_missions: 2
mission:
  budget_s: 120.0
