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


def _committed_records():
    from ippal.report.records import load_record

    root = Path(__file__).resolve().parents[2] / "docs"
    paths = [*root.glob("studies/*/jobs/*.json"), *root.glob("benchmarks/platform_replicates/superseded/*/jobs/*.json")]
    return [load_record(path) for path in sorted(paths)]


def test_platforms_measured_to_compute_the_same_bits_count_as_one_and_no_other_is_merged():
    by_raw = {platform.raw_key(r.platform): r.platform for r in _committed_records() if r.platform is not None}
    for alias, canonical in platform.SAME_RESULTS.items():
        assert alias in by_raw and canonical in by_raw and alias != canonical
        assert platform.key(by_raw[alias]) == platform.key(by_raw[canonical]) == canonical
        assert canonical not in platform.SAME_RESULTS  # one step: a canonical key is never an alias
    others = [p for raw, p in by_raw.items() if raw not in platform.SAME_RESULTS]
    assert len({platform.key(p) for p in others}) == len(others)  # every other platform keeps its own key
    assert platform.key(None) is None and platform.raw_key(None) is None


def test_every_committed_pair_of_one_config_on_two_merged_platforms_has_identical_results():
    """The evidence :data:`SAME_RESULTS` rests on, re-checked on every committed record: two records of one
    config (its identity fields) made on two platforms that count as one give the same metrics, every field
    of every iteration. At least two such pairs exist for each merge."""
    records = _committed_records()
    for alias, canonical in platform.SAME_RESULTS.items():
        made = {raw: [r for r in records if platform.raw_key(r.platform) == raw] for raw in (alias, canonical)}
        pairs = [
            (a, b)
            for a in made[alias]
            for b in made[canonical]
            if sorted(a.config.items(), key=str) == sorted(b.config.items(), key=str)
        ]
        assert len(pairs) >= 2, alias
        for a, b in pairs:
            assert a.rows == b.rows, (a.name, b.name)
