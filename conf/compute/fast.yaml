# @package _global_
# The default: float32 training in channels-last (NHWC) layout, and inference (missions, evaluation)
# under bfloat16 autocast in channels-last layout. Training keeps float32 because bfloat16 training
# measurably learned worse here (compute=bf16; docs/benchmarks.md), while bfloat16 inference is about
# 4x faster on CPUs with AVX-512-BF16/AMX. Results differ from compute=fp32 by rounding (another draw of
# the same method; its effect on final mIoU over seeds is in docs/benchmarks.md). On CPUs without
# native bfloat16 use compute=fp32.
pretrain:
  train:
    channels_last: true
train:
  channels_last: true
inference:
  precision: bf16-mixed
  channels_last: true
