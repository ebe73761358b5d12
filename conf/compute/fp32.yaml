# @package _global_
# The default: float32 in the standard (NCHW) memory layout for training and inference (the typed
# tree's defaults), the arithmetic of the code before the compute group existed (except that MC dropout
# now computes the dropout-free prefix of the network once per image: the same masks, probabilities
# equal to ~1e-7). compute=fast and compute=bf16 are faster on CPUs with AVX-512-BF16/AMX but were not
# shown to learn the same (docs/benchmarks.md#compute-settings), so they are options, not the default.
