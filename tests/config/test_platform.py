"""The compute platform: what a fingerprint holds, which fields part two platforms, the legacy stamp."""

from __future__ import annotations

from pathlib import Path

from ippal.config import platform

CPUINFO = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 25
model\t\t: 17
model name\t: AMD EPYC
flags\t\t: fpu sse4_2 avx avx2 fma avx512f avx512bw avx512_bf16 sha_ni

processor\t: 1
vendor_id\t: GenuineIntel
model name\t: not the first block
"""


def _amd(tmp_path: Path) -> dict:
    info = tmp_path / "cpuinfo"
    info.write_text(CPUINFO)
    return platform.describe(platform._cpuinfo(info), "x86_64", "2.13.0+cpu", None)


def test_the_first_processor_block_gives_vendor_model_and_the_kernel_flags_only(tmp_path):
    described = _amd(tmp_path)
    assert described == {
        "machine": "x86_64",
        "cpu_vendor": "AuthenticAMD",
        "cpu_family": "25",
        "cpu_model_number": "17",
        "cpu_model": "AMD EPYC",
        "isa": ["avx", "avx2", "avx512_bf16", "avx512bw", "avx512f", "fma", "sse4_2"],
        "torch": "2.13.0+cpu",
        "accelerator": None,
    }
    assert platform._cpuinfo(tmp_path / "absent") == {}


def test_the_key_parts_cpus_instruction_sets_torch_and_accelerators_but_not_numpy(tmp_path):
    amd = _amd(tmp_path)
    assert platform.key(amd) == platform.key(dict(amd)) and len(platform.key(amd)) == 12
    assert platform.key({**amd, "numpy": "9.9", "cpu_capability": "AVX2"}) == platform.key(amd)
    for field, value in [
        ("cpu_model", "Intel Xeon"),
        ("isa", ["avx", "avx2"]),
        ("torch", "2.14.1"),
        ("accelerator", "NVIDIA H100 (CUDA 12.8)"),
        ("cpu_model_number", "1"),
    ]:
        assert platform.key({**amd, field: value}) != platform.key(amd), field
    assert platform.key(None) is None


def test_the_legacy_platform_is_no_measured_machine_and_labels_name_the_cpu(tmp_path):
    assert platform.key(platform.LEGACY) not in (platform.here(), platform.key(_amd(tmp_path)))
    assert (
        platform.label(_amd(tmp_path))
        == f"AMD EPYC (x86_64, avx512f, torch 2.13.0+cpu) [{platform.key(_amd(tmp_path))}]"
    )
    assert platform.label(None) == "not recorded"
    here = platform.fingerprint()
    assert platform.here() == platform.key(here) and here["torch"].startswith("2.")
