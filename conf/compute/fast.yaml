# @package _global_
# float32 training in channels-last (NHWC) layout, and inference (missions, evaluation) under bfloat16
# autocast in channels-last layout: in sweep jobs on a CPU with AVX-512-BF16/AMX, missions 1.3x and
# evaluation 2.6x faster, training no faster (docs/benchmarks.md#compute-settings). Over 3
# seeds its re-trainings reached a lower validation mIoU than compute=fp32 (0.55 vs 0.61, one
# pre-trained network per setting, so not separated from that network's draw): an option, not the
# default. On CPUs without native bfloat16 it is slower, and a stage says so.
pretrain:
  train:
    channels_last: true
train:
  channels_last: true
inference:
  precision: bf16-mixed
  channels_last: true
