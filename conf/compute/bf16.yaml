# @package _global_
# bfloat16 autocast and channels-last (NHWC) layout for pre-training, re-training and inference: the
# fastest setting on CPUs with AVX-512-BF16/AMX (in sweep jobs re-training 1.8x, missions 1.6x and
# evaluation 2.9x faster; docs/benchmarks.md#compute-settings). Over 3 seeds its re-trainings reached a lower
# validation mIoU than compute=fp32 (0.55 vs 0.61, as compute=fast did; one pre-trained network per
# setting, so not separated from that network's draw): an option, not the default. On GPUs bfloat16
# training is the usual choice (Ampere and later).
pretrain:
  train:
    precision: bf16-mixed
    channels_last: true
train:
  precision: bf16-mixed
  channels_last: true
inference:
  precision: bf16-mixed
  channels_last: true
