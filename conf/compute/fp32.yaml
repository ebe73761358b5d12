# @package _global_
# Float32 in the standard (NCHW) memory layout for training and inference: the typed tree's defaults,
# reproducing results of code before the compute group existed bit for bit. Use it on CPUs without
# native bfloat16 (no AVX-512-BF16 or AMX), where `compute=bf16` is slower instead of faster.
