# @package _global_
# bfloat16 autocast and channels-last (NHWC) memory layout for pre-training, re-training and inference:
# about 2x faster training and 4x faster inference on CPUs with AVX-512-BF16/AMX (measured in
# docs/benchmarks.md, with its effect on final mIoU over seeds). Rounding differs from `compute=fp32`,
# so results are another draw of the same method; on CPUs without native bfloat16 use compute=fp32.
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
