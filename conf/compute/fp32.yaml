# @package _global_
# Float32 in the standard (NCHW) memory layout for training and inference: the typed tree's defaults,
# the arithmetic of the code before the compute group existed (except that MC dropout now computes the
# dropout-free prefix of the network once per image: the same masks, probabilities equal to ~1e-7).
# Use it on CPUs without native bfloat16 (no AVX-512-BF16 or AMX), where compute=fast's bfloat16
# inference is slower instead of faster.
