"""Whether this machine computes bfloat16 natively, and a warning where ``bf16-mixed`` would be slow.

bfloat16 autocast pays off on CPUs with AVX-512-BF16 or AMX (oneDNN's bf16 kernels) and on GPUs; on
other CPUs oneDNN emulates it and training gets slower instead of faster (conf/compute/fp32.yaml).
"""

from __future__ import annotations

import functools
import logging

import torch

logger = logging.getLogger(__name__)


@functools.cache
def native_bf16_cpu() -> bool:
    """True when oneDNN has native bfloat16 kernels on this CPU (AVX-512-BF16 or AMX)."""
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):  # a torch build without oneDNN
        return False


@functools.cache
def warn_if_slow(precision: str, device_type: str, key: str) -> None:
    """Log a warning (once per process and key) when ``precision`` asks for bf16 on a CPU without it."""
    if precision.startswith("bf16") and device_type == "cpu" and not native_bf16_cpu():
        logger.warning(
            f"{key} = {precision!r} on a CPU without native bfloat16 (no AVX-512-BF16/AMX): slower than "
            "float32 here; compose with compute=fp32"
        )
