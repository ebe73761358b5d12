"""The GPU check (benchmarks/gpu_check.py): refuses without CUDA, its CPU dry run passes, and its
agreement checks fail when the device side computes something else.

No GPU is needed: the dry run compares the CPU with itself (so every check must pass), and the
fault tests hand the "device" side a broken network to show that the checks can fail.
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys

import pytest
import torch

from tests.conftest import PROJECT_ROOT

BENCHMARKS = PROJECT_ROOT / "benchmarks"
sys.path.append(str(BENCHMARKS))  # the scripts import each other by name, as when run from benchmarks/

import gpu_agreement as ga  # noqa: E402

CPU = torch.device("cpu")
TOL = ga.Tolerances()


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(PROJECT_ROOT / "src"), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env.update(extra)
    return env


def test_refuses_without_cuda_with_exit_code_2_and_a_message():
    # CUDA_VISIBLE_DEVICES="" hides any GPU, so this holds on GPU machines too.
    done = subprocess.run(
        [sys.executable, str(BENCHMARKS / "gpu_check.py")],
        capture_output=True,
        text=True,
        env=_env(CUDA_VISIBLE_DEVICES=""),
        timeout=120,
        check=False,
    )
    assert done.returncode == 2, done.stderr
    assert "CUDA is not available" in done.stderr
    assert "--device cpu --small" in done.stderr
    assert done.stdout == ""


def test_dry_run_on_the_cpu_passes_every_check(tmp_path):
    """The wrapper runs all four parts on the CPU at the reduced size; every bounded check passes."""
    result = tmp_path / "result.json"
    done = subprocess.run(
        [
            "bash",
            str(BENCHMARKS / "gpu_check.sh"),
            *("--device", "cpu", "--small", "--threads", "1"),
            *("--out", str(tmp_path / "work"), "--json", str(result)),
        ],
        capture_output=True,
        text=True,
        env=_env(GPU_CHECK_TIMEOUT_S="300"),
        timeout=330,
        check=False,
    )
    assert done.returncode == 0, done.stdout + done.stderr[-4000:]
    data = json.loads(result.read_text())
    assert data["passed"] is True and data["small"] is True
    checks = data["checks"]
    failed = [c for c in checks if c["ok"] is False]
    assert not failed
    by_part: dict[str, list[dict]] = {}
    for c in checks:
        by_part.setdefault(c["part"], []).append(c)
    assert set(by_part) == {"device", "agreement", "throughput", "e2e"}
    names = " | ".join(c["name"] for c in by_part["agreement"] if c["ok"])
    for expected in (
        "deterministic pass, float32, TF32 off",
        "identical masks",
        "device RNG",
        "mean BALD",
        "training step: gradients",
        "training step: AdamW update",
        "Lightning fit",
    ):
        assert expected in names
    e2e = {c["name"]: c for c in by_part["e2e"]}
    assert e2e["every stage ran"]["value"] == "9 of 9"
    assert e2e["test metrics finite (pre-trained and final mIoU, accuracy, F1, ECE)"]["ok"]
    assert e2e["checkpoints finite"]["ok"] and e2e["mission 1: maps finite, images collected"]["ok"]
    assert set(data["stages"]) == {
        "tile_dataset",
        "pretrain",
        "mission@0",
        "label@0",
        "retrain@0",
        "mission@1",
        "label@1",
        "retrain@1",
        "evaluate",
    }
    assert len(data["throughput"]) == 3 and all(s["images_per_s"] > 0 and s["finite"] for s in data["throughput"])
    # The Markdown table on stdout.
    assert "## GPU check on CPU (dry run) --small: PASSED" in done.stdout
    assert "| agreement | deterministic pass, float32, TF32 off: logits |" in done.stdout


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """One torch thread: on a shared 2-core machine, two threads waiting for each other are far slower."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def case(one_thread) -> ga.SmallCase:
    return ga.make_case(32, 4, seed=0, warm_steps=5)


def _perturbed(network: torch.nn.Module, scale: float) -> torch.nn.Module:
    net = copy.deepcopy(network)
    with torch.no_grad():
        for p in net.parameters():
            p.mul_(1.0 + scale)
    return net


def _with_dropout(network: torch.nn.Module, p: float) -> torch.nn.Module:
    net = copy.deepcopy(network)
    for m in net.modules():
        if isinstance(m, torch.nn.Dropout2d):
            m.p = p
    return net


def test_the_deterministic_and_identical_mask_checks_fail_on_other_weights(case):
    assert all(c.ok for c in ga.deterministic_pass(case, CPU, False, TOL))
    off = _perturbed(case.network, 1e-3)
    assert not any(c.ok for c in ga.deterministic_pass(case, CPU, False, TOL, device_network=off))
    assert all(c.ok for c in ga.mc_identical_masks(case, CPU, 4, TOL))
    assert not ga.mc_identical_masks(case, CPU, 4, TOL, device_network=off)[0].ok


def test_fixed_masks_are_dropout2d_masks(case):
    """FixedDropout with drawn masks zeroes whole channels at rate p and scales the rest by 1 / (1 - p)."""
    net = ga.with_fixed_dropout(case.network)
    layers = ga.dropout_layers(net)
    assert len(layers) == sum(isinstance(m, torch.nn.Dropout2d) for m in case.network.modules())
    masks = ga.draw_masks(net, 64, torch.Generator().manual_seed(0))
    values = torch.cat([m.flatten() for m in masks])
    assert set(values.unique().tolist()) == {0.0, 2.0}
    assert abs(float((values == 0).float().mean()) - 0.5) < 0.02
    assert all(m.shape[2:] == (1, 1) for m in masks)


def test_the_mc_statistics_check_fails_when_the_device_samples_another_distribution(case):
    """A lower dropout rate on the "device" (as a device ignoring the rate would) moves the BALD ratio."""
    samples = 20
    good = ga.mc_device_rng(case, CPU, samples, TOL)
    assert all(c.ok for c in good), good
    weak = ga.mc_device_rng(case, CPU, samples, TOL, device_network=_with_dropout(case.network, 0.1))
    assert (
        not weak[1].ok
        and ga.mc_statistics(case, CPU, samples, device_network=_with_dropout(case.network, 0.1)).bald_ratio
        < TOL.mc_bald_ratio[0]
    )


def test_the_training_step_check_fails_on_another_learning_rate_or_weights(case):
    assert all(c.ok for c in ga.training_step_agreement(case, CPU, TOL))
    rows = ga.training_step_agreement(case, CPU, TOL, device_lr=1e-3)
    assert rows[0].ok and not rows[2].ok  # same loss and gradients, another update
    rows = ga.training_step_agreement(case, CPU, TOL, device_network=_perturbed(case.network, 1e-2))
    assert not any(r.ok for r in rows)


def test_the_tolerances_script_emulates_tf32_rounding():
    import gpu_tolerances

    x = torch.tensor([1.0, 1.0 + 2**-11, 1.0 + 2**-10, 1.0 + 3 * 2**-11, -3.0e-5])
    y = gpu_tolerances.to_tf32(x)
    # 10 mantissa bits: 1 + 2^-11 is a tie to even (down), 1 + 3 * 2^-11 a tie up.
    assert y.tolist()[:4] == [1.0, 1.0, 1.0 + 2**-10, 1.0 + 2**-9]
    assert abs(float(y[4]) / -3.0e-5 - 1) < 2**-10


def test_the_gpu_check_preset_is_paper_scale():
    from tests.conftest import compose_params

    params = compose_params(["experiment=gpu_check"])
    assert list(params.uav.camera.resolution_px) == [400, 400]
    assert params.model.name == "erfnet_full" and params.model.dropout == 0.5
    assert params.inference.samples == 50 and params.inference.device == "cuda"
    assert params.num_missions == 2 and params.mission.budget_s == 1800.0
    assert params.train.accelerator == "gpu" and params.pretrain.train.accelerator == "gpu"
    # The 60 m footprint covers 400 world pixels: images are not upsampled.
    footprint_px = 2 * params.uav.camera.altitude_m / params.dataset.world.synthetic.gsd_m
    assert footprint_px == pytest.approx(400)


def test_the_dry_run_overrides_make_a_cpu_experiment():
    import gpu_check
    from tests.conftest import compose_params

    params = compose_params(["experiment=gpu_check", *gpu_check.CPU_E2E, *gpu_check.SMALL_E2E])
    assert params.inference.device == "cpu" and params.train.precision == "32-true"
    assert params.train.accelerator == "cpu" and params.pretrain.train.accelerator == "cpu"
    assert list(params.uav.camera.resolution_px) == [32, 32]


def test_a_part_that_runs_out_of_time_or_fails_becomes_a_failed_row():
    import time

    import gpu_check

    rows: list = []
    assert gpu_check.run_part("slow", 0.2, lambda found: time.sleep(5), rows) is True
    assert rows[-1].ok is False and rows[-1].name == "finished in time" and rows[-1].bound == "<= 0 s"

    def broken(found: list) -> None:
        found.append(ga.Check("broken", "a first check", "1", "", True))
        raise ValueError("a kernel without a deterministic implementation\nsecond line")

    assert gpu_check.run_part("broken", 5.0, broken, rows) is True
    assert rows[-2].name == "a first check"  # what the part found before the error stays
    assert rows[-1].ok is False and rows[-1].value == "ValueError: a kernel without a deterministic implementation"

    def terminated(found: list) -> None:
        raise gpu_check.Terminated("SIGTERM")

    assert gpu_check.run_part("late", 5.0, terminated, rows) is False  # the caller skips the remaining parts
    assert rows[-1].ok is False and "SIGTERM" in rows[-1].value
