"""The compute platform a job's numbers were made on: CPU, instruction sets, torch build, accelerator.

A CPU result repeats bit for bit on the same kind of machine only: two CPUs that differ in vendor, model
or vector instructions run other kernels (oneDNN and MKL pick theirs per CPU), sum in another order and,
over a pre-training of thousands of steps, end at another network (measured: an AMD EPYC with AVX-512
gives the dubai world's seed 0 a pre-trained network of test mIoU 0.5209 where a Xeon gave 0.5308;
``docs/sweeps.md``). Two sweep jobs of one seed are paired because they start from the same pre-trained
network, so a pair is only sound when both were made on one platform. ``job.json`` and the study records
keep the :func:`fingerprint` of the machine that computed the job; copies and restores keep their
source's; reports pair only jobs of the same :func:`key`.
"""

from __future__ import annotations

import functools
import hashlib
import json
import platform as _platform
from pathlib import Path
from typing import Any

ISA_FLAGS = (
    "sse4_2",
    "avx",
    "avx2",
    "fma",
    "avx512f",
    "avx512bw",
    "avx512vl",
    "avx512_vnni",
    "avx512_bf16",
    "avx512_fp16",
    "amx_tile",
    "amx_bf16",
    "amx_int8",
)
"""The x86 flags of ``/proc/cpuinfo`` that select torch's, oneDNN's and MKL's kernels (others are left out)."""

KEY_FIELDS = ("machine", "cpu_vendor", "cpu_family", "cpu_model_number", "cpu_model", "isa", "torch", "accelerator")
"""The fingerprint fields :func:`key` hashes. ``numpy`` and ``cpu_capability`` follow from these (kept for
reading only), so a numpy upgrade alone does not part two platforms."""

LEGACY = {
    "machine": "x86_64",
    "cpu_vendor": "GenuineIntel",
    "cpu_family": None,
    "cpu_model_number": None,
    "cpu_model": "Intel Xeon, 2 cores, AVX-512-BF16 and AMX (model string not recorded)",
    "isa": ["amx_bf16", "amx_tile", "avx2", "avx512_bf16", "avx512f"],
    "torch": "2.13.0+cpu",
    "accelerator": None,
    "inferred": (
        "stamped on 2026-12-21 on the records collected before platforms were recorded (2026-12-14 to "
        "2026-12-15): all were made on the 2-core Xeon of those sessions (docs/benchmarks.md), and every "
        "record of one world, seed and pre-training has the same iteration-0 test metrics"
    ),
}
"""The platform of the records collected before :func:`fingerprint` existed, as far as it is known; its
:func:`key` equals no measured machine's, so nothing made on another machine is paired with them."""


def _cpuinfo(path: Path = Path("/proc/cpuinfo")) -> dict[str, str]:
    """The first processor's block of ``/proc/cpuinfo`` as key -> value; empty where there is none."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return {}
    out: dict[str, str] = {}
    for line in text.split("\n\n", 1)[0].splitlines():
        name, sep, value = line.partition(":")
        if sep:
            out[name.strip()] = value.strip()
    return out


def describe(cpuinfo: dict[str, str], machine: str, torch_version: str, accelerator: str | None) -> dict[str, Any]:
    """The fingerprint of a machine from its ``/proc/cpuinfo`` block (see :func:`fingerprint`)."""
    flags = set(cpuinfo.get("flags", "").split())
    return {
        "machine": machine,
        "cpu_vendor": cpuinfo.get("vendor_id") or cpuinfo.get("CPU implementer") or None,
        "cpu_family": cpuinfo.get("cpu family") or None,
        "cpu_model_number": cpuinfo.get("model") or None,
        "cpu_model": cpuinfo.get("model name") or _platform.processor() or None,
        "isa": sorted(flags & set(ISA_FLAGS)),
        "torch": torch_version,
        "accelerator": accelerator,
    }


@functools.cache
def fingerprint() -> dict[str, Any]:
    """This machine's platform: architecture, CPU vendor / family / model number / model name, the
    :data:`ISA_FLAGS` it has, the torch version, the CUDA device's name and CUDA version where one is
    visible (None otherwise), and, for reading only, numpy's version and torch's CPU kernel level."""
    import numpy as np
    import torch

    accelerator = None
    if torch.cuda.is_available():
        accelerator = f"{torch.cuda.get_device_name(0)} (CUDA {torch.version.cuda})"
    out = describe(_cpuinfo(), _platform.machine(), torch.__version__, accelerator)
    out["numpy"] = np.__version__
    out["cpu_capability"] = torch.backends.cpu.get_cpu_capability()
    return out


SAME_RESULTS: dict[str, str] = {
    "71d4a4af7d0f": "17699f3c6ab9",
}
"""Platforms measured to compute the same bits, each :func:`raw_key` -> the key it is counted as.

``71d4a4af7d0f``, an AMD EPYC of family 26 model 2 with AVX-512 (2026-12-24), is ``17699f3c6ab9``, an AMD
EPYC of family 25 model 17 with the same :data:`ISA_FLAGS` (2026-12-21/22): the dubai world's seed-2
pre-training (two threads) and both of its dense-label CMA-ES and coverage chains (one thread each: ten
missions with MC-dropout BALD, labels, re-trainings, the evaluations) gave identical metrics, every field
of every iteration (``study_labelling_dubai`` against ``study_acquisition_dubai``; a test checks every
such pair of committed records). Two CPU models are only merged on such a measurement: the same flags
alone do not prove it (oneDNN also sizes its blocks by the caches)."""


def raw_key(platform: dict[str, Any] | None) -> str | None:
    """12 hex digits of SHA-256 over the :data:`KEY_FIELDS` of ``platform``; None for None (not recorded)."""
    if platform is None:
        return None
    text = json.dumps({k: platform.get(k) for k in KEY_FIELDS}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def key(platform: dict[str, Any] | None) -> str | None:
    """The platform ``platform`` counts as: its :func:`raw_key`, or the key :data:`SAME_RESULTS` merges it
    into; None for None (not recorded). Two jobs pair, resume and copy each other's results only when their
    keys are equal."""
    raw = raw_key(platform)
    return SAME_RESULTS.get(raw, raw) if raw is not None else None


def here() -> str:
    """:func:`key` of this machine."""
    return str(key(fingerprint()))


def label(platform: dict[str, Any] | None) -> str:
    """A short human name: ``AMD EPYC (x86_64, avx512f, torch 2.13.0) [3f0c...]``, or ``not recorded``."""
    if platform is None:
        return "not recorded"
    isa = platform.get("isa") or []
    widest = next((flag for flag in ("avx512f", "avx2") if flag in isa), None)
    parts = [str(platform.get("machine") or "?"), *([widest] if widest else []), f"torch {platform.get('torch')}"]
    if platform.get("accelerator"):
        parts.append(str(platform["accelerator"]))
    name = platform.get("cpu_model") or platform.get("cpu_vendor") or "?"
    return f"{name} ({', '.join(parts)}) [{key(platform)}]"
