# @package _global_
# bfloat16 autocast and channels-last (NHWC) memory layout for pre-training, re-training and inference:
# about 2x faster training and 4x faster inference on CPUs with AVX-512-BF16/AMX, but re-training in
# bfloat16 learned measurably worse on the default world (validation and test mIoU over seeds in
# docs/benchmarks.md), so the default is compute=fast (float32 training). Kept to reproduce that
# measurement and for GPUs, where bfloat16 training is the usual choice.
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
