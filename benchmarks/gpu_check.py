"""GPU check: CPU-GPU agreement, paper-scale images/s and two paper-scale missions on CUDA, in <= 8 minutes.

Parts (each under its own time limit; a part that fails or runs out of time fails its row, the
others still run):

1. ``device``: torch and CUDA versions, the GPU's name and memory, a kernel that runs.
2. ``agreement``: the same weights and inputs on the CPU and the GPU (``gpu_agreement.py``):
   deterministic pass, MC dropout with identical masks and with the GPU's own generator, one
   training step, the project's Lightning ``fit``.
3. ``throughput``: images/s of the full-width ERFNet at 400 px: training steps (float32 and
   16-mixed), a deterministic pass and MC dropout with T = 50 through the project's ``predict``.
4. ``e2e``: the whole chain of ``experiment=gpu_check`` (400 px, full ERFNet, T = 50, two
   missions) in ``<out>/e2e``; the metrics, maps and checkpoints must be finite.

Prints Markdown tables and writes them as JSON. Exit status: 0 every check passed, 1 a check
failed or a part ran out of time, 2 refused (CUDA absent, or packages missing).

Without CUDA it refuses (exit 2) unless run as ``--device cpu``: a dry run of the same code on the
CPU, meant with ``--small`` (32-64 px, tiny worlds, a few steps), which is how the tests run it.

Usage: bash benchmarks/gpu_check.sh [--device cuda|cpu] [--small] [--out DIR] [--json FILE]
       [--parts device,agreement,throughput,e2e] [--override key=value ...] [--threads N]
"""

from __future__ import annotations

import os

# Before torch initialises cuBLAS: Lightning's deterministic=True needs it (it sets it too, later).
os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
os.environ.setdefault("IPPAL_PROGRESS", "0")
os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
os.environ.setdefault("DO_NOT_TRACK", "true")

import argparse
import faulthandler
import importlib.util
import json
import logging
import math
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXIT_OK, EXIT_FAILED, EXIT_REFUSED = 0, 1, 2
PARTS = ("device", "agreement", "throughput", "e2e")

REQUIRED = {
    "torch": "torch (a CUDA build for the GPU)",
    "numpy": "numpy",
    "lightning": "lightning",
    "hydra": "hydra-core",
    "omegaconf": "omegaconf",
    "antlr4": "antlr4-python3-runtime (omegaconf's parser)",
    "yaml": "pyyaml",
    "cma": "cma",
    "cv2": "opencv-python-headless",
    "matplotlib": "matplotlib",
    "PIL": "pillow",
    "tqdm": "tqdm",
    "filelock": "filelock",
    "ippal": "ippal itself (pip install -e . in the project, or run through benchmarks/gpu_check.sh)",
}
"""Modules the check imports -> what provides them (MLflow and DVC are not needed: tracking is off)."""


@dataclass(frozen=True)
class Budget:
    """Seconds each part may take. Their sum plus start-up stays under the wrapper's 480 s, so that the
    table is printed even when every part runs out of time (on an H100 the check takes 3-5 minutes)."""

    device: float = 20.0
    agreement: float = 90.0
    throughput: float = 80.0
    e2e: float = 240.0

    def total(self) -> float:
        return self.device + self.agreement + self.throughput + self.e2e


@dataclass(frozen=True)
class Scale:
    """Sizes of the agreement and throughput parts."""

    agreement_px: int
    agreement_batch: int
    samples: int
    """T of MC dropout (agreement and throughput)."""
    throughput_px: int
    train_batch: int
    infer_images: int
    mc_images: int
    seconds: float
    """Timed seconds per throughput measurement (after warm-up calls)."""
    warm_steps: int
    """CPU training steps that give the agreement case's network non-initial weights."""


PAPER = Scale(64, 16, 50, 400, 8, 32, 8, 5.0, 20)
SMALL = Scale(32, 8, 20, 32, 4, 8, 2, 0.2, 10)

SMALL_E2E = [
    "dataset.world.synthetic.size_px=[320,320]",
    "dataset.world.synthetic.gsd_m=0.5",
    "dataset.holdout.synthetic.size_px=[320,320]",
    "dataset.holdout.synthetic.gsd_m=0.5",
    "dataset.pretrain.synthetic.size_px=[320,320]",
    "dataset.pretrain.synthetic.gsd_m=0.5",
    "dataset.sets.pretrain=16",
    "dataset.sets.pretrain_val=4",
    "dataset.sets.val=4",
    "dataset.sets.test=8",
    "dataset.sets.val_fraction=0.4",
    "dataset.sets.pretrain_val_fraction=0.4",
    "uav.camera.altitude_m=16.0",
    "uav.camera.resolution_px=[32,32]",
    "mapping.cell_m=1.0",
    "mission.budget_s=90.0",
    "inference.samples=4",
    "pretrain.train.batch_size=4",
    "pretrain.train.max_steps=4",
    "pretrain.train.val_every_steps=2",
    "train.max_steps=2",
    "train.val_every_steps=2",
    "planner.maxiter=5",
]
"""``--small``: the preset shrunk to tiny worlds, 32 px images and a few steps (CPU dry run)."""

CPU_E2E = [
    "inference.device=cpu",
    "pretrain.train.accelerator=cpu",
    "train.accelerator=cpu",
    "pretrain.train.precision=32-true",
    "train.precision=32-true",
]

logger = logging.getLogger("gpu_check")


class PartTimeout(BaseException):
    """A part ran past its budget (a BaseException: no ``except Exception`` on the way swallows it)."""


class Terminated(BaseException):
    """SIGTERM (the wrapper's ``timeout``): stop the part running, skip the rest, print what there is."""


def _terminate(signum, frame):
    raise Terminated("terminated (SIGTERM), the remaining parts are skipped")


# --------------------------------------------------------------------------- refusals


def missing_packages() -> list[str]:
    return [what for module, what in REQUIRED.items() if importlib.util.find_spec(module) is None]


def cuda_refusal(torch_module) -> str:
    build = "a CPU-only build" if torch_module.version.cuda is None else f"built for CUDA {torch_module.version.cuda}"
    return (
        f"gpu_check: CUDA is not available (torch {torch_module.__version__}, {build}; "
        f"CUDA_VISIBLE_DEVICES={os.environ.get('CUDA_VISIBLE_DEVICES', '<unset>')}). Run it on a machine with an "
        "NVIDIA GPU and a CUDA build of torch, or run `bash benchmarks/gpu_check.sh --device cpu --small` for a "
        "dry run of the script on the CPU at a reduced size."
    )


# --------------------------------------------------------------------------- running parts


def run_part(name: str, seconds: float, body: Callable[[list], None], rows: list) -> bool:
    """Run ``body`` (appends Check rows to the list it is given) under a time limit; an error or a
    timeout becomes a failed row after the rows the part had already added.

    Returns False once the check was terminated (SIGTERM): the caller skips the remaining parts.
    """
    from gpu_agreement import Check

    reset_torch_state()

    def expire(signum, frame):
        raise PartTimeout(f"part '{name}' ran past its {seconds:.0f} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    started = time.perf_counter()
    carry_on = True
    try:
        body(rows)
    except (PartTimeout, Terminated) as exc:
        logger.error("%s", exc)
        carry_on = not isinstance(exc, Terminated)
        stopped = f"stopped after {time.perf_counter() - started:.0f} s" + ("" if carry_on else " (SIGTERM)")
        rows.append(Check(name, "finished in time", stopped, f"<= {seconds:.0f} s", False))
    except Exception as exc:
        rows.append(error_row(name, "ran without an error", exc))
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    logger.info("part %s: %.1f s", name, time.perf_counter() - started)
    return carry_on


def error_row(part: str, name: str, exc: Exception):
    """A failed row naming the exception (its first line); the traceback goes to the log."""
    from gpu_agreement import Check

    logger.error("%s: %s failed:\n%s", part, name, traceback.format_exc())
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return Check(part, name, f"{type(exc).__name__}: {first[:300]}", "no error", False)


def reset_torch_state() -> None:
    """Undo what an earlier part (Lightning's deterministic=True) left switched on for the process."""
    import torch

    torch.use_deterministic_algorithms(False)
    torch.backends.cudnn.deterministic = False
    torch.backends.cudnn.benchmark = False


# --------------------------------------------------------------------------- parts


def device_part(device) -> list:
    import torch

    from gpu_agreement import Check

    rows = [Check("device", "torch", f"{torch.__version__} (CUDA build: {torch.version.cuda})", "", None)]
    if device.type != "cuda":
        return [*rows, Check("device", "device", f"CPU, {torch.get_num_threads()} threads (dry run)", "", None)]
    props = torch.cuda.get_device_properties(device)
    rows.append(
        Check(
            "device",
            "GPU",
            f"{props.name}, {props.total_memory / 2**30:.1f} GiB, compute capability {props.major}.{props.minor}, "
            f"{props.multi_processor_count} SMs",
            "",
            None,
        )
    )
    rows.append(Check("device", "cuDNN", str(torch.backends.cudnn.version()), "", None))
    driver = nvidia_driver()
    if driver:
        rows.append(Check("device", "driver", driver, "", None))
    x = torch.randn(1024, 1024, device=device)
    value = float((x @ x).square().mean())
    rows.append(
        Check("device", "a matrix product on the GPU", f"mean square {value:.1f}", "finite", math.isfinite(value))
    )
    return rows


def nvidia_driver() -> str:
    try:
        out = subprocess.run(
            ["nvidia-smi", "--query-gpu=driver_version", "--format=csv,noheader"],
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return out.stdout.strip().splitlines()[0] if out.returncode == 0 and out.stdout.strip() else ""


@dataclass
class Speed:
    """One throughput measurement."""

    what: str
    px: int
    batch: int
    images_per_s: float
    peak_gib: float | None
    finite: bool


def timed(fn: Callable[[], object], seconds: float, sync: Callable[[], None]) -> tuple[float, object]:
    """Seconds per call of ``fn`` after two warm-up calls, timed for at least ``seconds``; its last result."""
    fn()
    result = fn()
    sync()
    n, start = 0, time.perf_counter()
    while n == 0 or time.perf_counter() - start < seconds:
        result = fn()
        n += 1
    sync()
    return (time.perf_counter() - start) / n, result


def throughput_part(device, scale: Scale, speeds: list[Speed]) -> list:
    """Full-width ERFNet (p = 0.5) at ``scale.throughput_px``: training, deterministic pass, MC dropout."""
    import numpy as np
    import torch
    import torch.nn.functional as F

    from gpu_agreement import Check
    from ippal.acquisition.uncertainty import BALD
    from ippal.learning.erfnet import ERFNet
    from ippal.learning.inference import InferenceConfig, predict

    cuda = device.type == "cuda"
    sync = (lambda: torch.cuda.synchronize(device)) if cuda else (lambda: None)
    px = scale.throughput_px
    torch.manual_seed(0)
    net = ERFNet(6, width=1.0, dropout=0.5).to(device)
    weights = torch.ones(6, device=device)
    x = torch.rand(scale.train_batch, 3, px, px, device=device)
    y = torch.randint(0, 6, (scale.train_batch, px, px), device=device)

    def measure(what: str, batch: int, fn: Callable[[], object], finite: Callable[[object], bool]) -> None:
        if cuda:
            torch.cuda.reset_peak_memory_stats(device)
        per_call, result = timed(fn, scale.seconds, sync)
        peak = torch.cuda.max_memory_allocated(device) / 2**30 if cuda else None
        speeds.append(Speed(what, px, batch, batch / per_call, peak, bool(finite(result))))
        logger.info("throughput %s: %.1f images/s", what, batch / per_call)

    def train_step(opt, scaler=None):
        net.train()
        with torch.autocast(device.type, dtype=torch.float16, enabled=scaler is not None):
            loss = F.cross_entropy(net(x), y, weight=weights)
        opt.zero_grad(set_to_none=True)
        if scaler is None:
            loss.backward()
            opt.step()
        else:
            scaler.scale(loss).backward()
            scaler.step(opt)
            scaler.update()
        return loss.detach()

    opt = torch.optim.AdamW(net.parameters(), lr=1e-4)
    measure(
        "training step, float32 (TF32 default)",
        scale.train_batch,
        lambda: train_step(opt),
        lambda loss: torch.isfinite(loss).item(),
    )
    if cuda:
        scaler = torch.amp.GradScaler("cuda")
        measure(
            "training step, 16-mixed (autocast float16)",
            scale.train_batch,
            lambda: train_step(opt, scaler),
            lambda loss: torch.isfinite(loss).item(),
        )
    net.eval()
    rng = np.random.default_rng(0)
    images = rng.integers(0, 256, (scale.infer_images, px, px, 3), dtype=np.uint8)
    deterministic = InferenceConfig("deterministic", chunk_size=100, device=str(device))
    measure(
        "deterministic pass (predict, chunk 100)",
        scale.infer_images,
        lambda: predict([net], images, deterministic),
        lambda p: torch.isfinite(p.probs).all().item(),
    )
    mc = InferenceConfig("mc_dropout", samples=scale.samples, chunk_size=100, device=str(device))
    mc_images = images[: scale.mc_images]
    measure(
        f"MC dropout T={scale.samples} + BALD statistics (predict, chunk 100)",
        scale.mc_images,
        lambda: predict([net], mc_images, mc, BALD.needs),
        lambda p: torch.isfinite(p.probs).all().item(),
    )
    bad = [s.what for s in speeds if not s.finite]
    return [
        Check(
            "throughput",
            f"losses and predictions of {len(speeds)} measurements finite",
            ", ".join(bad) or "all finite",
            "finite",
            not bad,
        )
    ]


def e2e_part(device, small: bool, overrides: Sequence[str], out: Path, stages: dict[str, float], rows: list) -> None:
    """The chain of ``experiment=gpu_check`` in ``out/e2e``, stage by stage (``stages`` gets the seconds
    of each finished one); then checks that metrics, maps and checkpoints are finite."""
    import torch

    from gpu_agreement import Check
    from ippal.config.compose import compose
    from ippal.pipeline.chain import steps

    chosen = ["experiment=gpu_check", *(CPU_E2E if device.type == "cpu" else []), *(SMALL_E2E if small else [])]
    params = compose([*chosen, *overrides], ROOT / "conf")
    rows.append(
        Check(
            "e2e",
            "configuration",
            f"{params.uav.camera.resolution_px[0]} px, {params.model.name}, T={params.inference.samples}, "
            f"{params.num_missions} missions, inference on {params.inference.device}, training on "
            f"{params.train.accelerator} ({params.train.precision})",
            "",
            None,
        )
    )
    root = out / "e2e"
    if root.exists():
        shutil.rmtree(root)
    root.mkdir(parents=True)
    if device.type == "cuda":
        torch.cuda.reset_peak_memory_stats(device)
    todo = list(steps(params))
    for step in todo:
        started = time.perf_counter()
        try:
            step.run(params, root)
        except Exception as exc:
            rows.append(error_row("e2e", f"stage {step.stage} ran without an error", exc))
            return
        stages[step.stage] = time.perf_counter() - started
        logger.info("e2e [%s] %.1f s", step.stage, stages[step.stage])
    rows.append(Check("e2e", "every stage ran", f"{len(stages)} of {len(todo)}", "all", len(stages) == len(todo)))
    rows.extend(finite_outputs(root, int(params.num_missions)))
    missions = range(int(params.num_missions))
    images = sum(
        json.loads((root / f"data/missions/mission_{i:02d}/metrics.json").read_text())["images"] for i in missions
    )
    mission_s = sum(stages[f"mission@{i}"] for i in missions)
    rows.append(
        Check(
            "e2e",
            "mission images (collected, each predicted with MC dropout)",
            f"{images} in {mission_s:.1f} s ({images / max(mission_s, 1e-9):.2f} images/s with planning and mapping)",
            "",
            None,
        )
    )
    if device.type == "cuda":
        peak = torch.cuda.max_memory_allocated(device) / 2**30
        rows.append(Check("e2e", "the chain used the GPU", f"peak {peak:.2f} GiB allocated", "> 0", peak > 0))


def finite_outputs(root: Path, num_missions: int) -> list:
    """Checks that the chain's metrics, maps and checkpoints hold finite numbers."""
    import numpy as np
    import torch

    from gpu_agreement import Check
    from ippal.learning.models import load_checkpoint

    keys = ("miou", "accuracy", "f1", "ece")
    summary = json.loads((root / "metrics/summary.json").read_text())
    values = {f"{part}/{k}": summary[part][k] for part in ("pretrained", "final") for k in keys}
    bad = [k for k, v in values.items() if not (isinstance(v, float) and math.isfinite(v))]
    rows = [
        Check(
            "e2e",
            "test metrics finite (pre-trained and final mIoU, accuracy, F1, ECE)",
            f"final mIoU {summary['final']['miou']:.3f}, ECE {summary['final']['ece']:.3f}"
            + (f"; not finite: {bad}" if bad else ""),
            "finite",
            not bad,
        )
    ]
    rows_eval = json.loads((root / "metrics/evaluation.json").read_text())["iterations"]
    bad = [r["iteration"] for r in rows_eval if not all(math.isfinite(r[k]) for k in keys)]
    rows.append(
        Check(
            "e2e",
            "per-iteration test metrics finite",
            f"{len(rows_eval)} models" + (f"; not finite: {bad}" if bad else ""),
            f"{num_missions + 1} models, finite",
            not bad and len(rows_eval) == num_missions + 1,
        )
    )
    for i in range(num_missions):
        folder = root / f"data/missions/mission_{i:02d}"
        metrics = json.loads((folder / "metrics.json").read_text())
        layers = {p.name: np.load(p) for p in sorted((folder / "maps").glob("*.npy"))}
        bad = [name for name, a in layers.items() if not np.isfinite(a.astype(np.float64)).all()]
        score = next(v for k, v in metrics.items() if k.startswith("mean_") and k.endswith("_observed"))
        ok = not bad and metrics["images"] >= 1 and metrics["mapped_fraction"] > 0 and math.isfinite(score)
        rows.append(
            Check(
                "e2e",
                f"mission {i}: maps finite, images collected",
                f"{metrics['images']} images, mapped {metrics['mapped_fraction']:.2f}, mean score "
                f"{score:.2e}, {len(layers)} map layers" + (f"; not finite: {bad}" if bad else ""),
                ">= 1 image, finite",
                ok,
            )
        )
    models = sorted((root / "data/models").glob("model_*/model.pt"))
    bad = []
    for path in models:
        checkpoint = load_checkpoint(path)
        if not all(
            torch.isfinite(t).all()
            for m in checkpoint.members
            for t in m.state_dict().values()
            if t.is_floating_point()
        ):
            bad.append(path.parent.name)
    rows.append(
        Check(
            "e2e",
            "checkpoints finite",
            f"{len(models)} models" + (f"; not finite: {bad}" if bad else ""),
            f"{num_missions + 1} models, finite",
            not bad and len(models) == num_missions + 1,
        )
    )
    return rows


# --------------------------------------------------------------------------- report


def report(device_label: str, rows: list, speeds: list[Speed], stages: dict[str, float], seconds: float) -> str:
    failed = [r for r in rows if r.ok is False]
    verdict = "PASSED" if not failed else f"FAILED ({len(failed)} of {sum(r.ok is not None for r in rows)} checks)"
    lines = [
        f"## GPU check on {device_label}: {verdict}, {seconds:.0f} s",
        "",
        "| part | check | measured | bound | result |",
        "|---|---|---|---|---|",
    ]
    mark = {True: "pass", False: "**FAIL**", None: "-"}
    for r in rows:
        lines.append(f"| {r.part} | {r.name} | {r.value} | {r.bound} | {mark[r.ok]} |")
    if speeds:
        lines += [
            "",
            "| throughput (full-width ERFNet, p = 0.5) | image px | batch | images/s | peak GPU GiB |",
            "|---|---|---|---|---|",
        ]
        for s in speeds:
            peak = f"{s.peak_gib:.2f}" if s.peak_gib is not None else "-"
            lines.append(f"| {s.what} | {s.px} | {s.batch} | {s.images_per_s:.1f} | {peak} |")
    if stages:
        lines += ["", "| e2e stage | seconds |", "|---|---|"]
        lines += [f"| `{k}` | {v:.1f} |" for k, v in stages.items()]
        lines.append(f"| all stages | {sum(stages.values()):.1f} |")
    return "\n".join(lines)


def parse(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--device",
        choices=("cuda", "cpu"),
        default="cuda",
        help="cuda (the check) or cpu (a dry run of the script, with --small)",
    )
    parser.add_argument("--small", action="store_true", help="reduced sizes (CPU dry run, tests)")
    parser.add_argument("--out", type=Path, default=None, help="working folder (default: a new temporary one)")
    parser.add_argument("--json", type=Path, default=None, help="results as JSON (default: <out>/gpu_check.json)")
    parser.add_argument("--parts", default=",".join(PARTS), help=f"comma-separated subset of {','.join(PARTS)}")
    parser.add_argument(
        "--override",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="extra composition overrides for the e2e part (repeatable)",
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=None,
        help="CPU threads (and the CPU affinity the pipeline's steps size their threads by)",
    )
    args = parser.parse_args(argv)
    args.parts = [p.strip() for p in args.parts.split(",") if p.strip()]
    unknown = [p for p in args.parts if p not in PARTS]
    if unknown:
        parser.error(f"--parts: unknown part(s) {unknown}; choose from {list(PARTS)}")
    return args


def limit_threads(n: int) -> None:
    import torch

    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, sorted(os.sched_getaffinity(0))[:n])
    torch.set_num_threads(n)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse(argv)
    missing = missing_packages()
    if missing:
        print(f"gpu_check: missing Python packages: {'; '.join(missing)}", file=sys.stderr)
        return EXIT_REFUSED
    import torch

    if args.device == "cuda" and not torch.cuda.is_available():
        print(cuda_refusal(torch), file=sys.stderr)
        return EXIT_REFUSED
    out = args.out or Path(tempfile.mkdtemp(prefix="ippal-gpu-check-"))
    out.mkdir(parents=True, exist_ok=True)
    logging.basicConfig(
        level=logging.INFO,
        format="%(asctime)s %(name)s %(levelname)s %(message)s",
        handlers=[logging.StreamHandler(sys.stderr), logging.FileHandler(out / "gpu_check.log")],
    )
    if args.threads:
        limit_threads(args.threads)
    from gpu_agreement import agreement_checks

    device = torch.device(args.device)
    scale = SMALL if args.small else PAPER
    budget = Budget()
    # A hang in native code (a driver call, a dead lock) is out of reach of the part timers: dump every
    # thread's stack and exit once the whole budget and a margin are spent.
    faulthandler.dump_traceback_later(budget.total() + 25, exit=True)
    signal.signal(signal.SIGTERM, _terminate)
    started = time.perf_counter()
    rows: list = []
    speeds: list[Speed] = []
    stages: dict[str, float] = {}
    precision = "16-mixed" if device.type == "cuda" else "32-true"

    def agreement(found: list) -> None:
        checks = agreement_checks(
            device, scale.agreement_px, scale.agreement_batch, scale.samples, precision, scale.warm_steps
        )
        for name, check in checks:
            try:  # one failing check (an error) does not hide the others
                found.extend(check())
            except Exception as exc:
                found.append(error_row("agreement", f"{name}: ran without an error", exc))

    parts: dict[str, tuple[float, Callable[[list], None]]] = {
        "device": (budget.device, lambda found: found.extend(device_part(device))),
        "agreement": (budget.agreement, agreement),
        "throughput": (budget.throughput, lambda found: found.extend(throughput_part(device, scale, speeds))),
        "e2e": (budget.e2e, lambda found: e2e_part(device, args.small, args.override, out, stages, found)),
    }
    for name in PARTS:
        if name in args.parts and not run_part(name, *parts[name], rows):
            break
    faulthandler.cancel_dump_traceback_later()
    seconds = time.perf_counter() - started
    label = torch.cuda.get_device_name(device) if device.type == "cuda" else "CPU (dry run)"
    print(report(label + (" --small" if args.small else ""), rows, speeds, stages, seconds), flush=True)
    failed = any(r.ok is False for r in rows)
    results = {
        "device": label,
        "small": args.small,
        "passed": not failed,
        "seconds": round(seconds, 1),
        "checks": [asdict(r) for r in rows],
        "throughput": [asdict(s) for s in speeds],
        "stages": {k: round(v, 2) for k, v in stages.items()},
        "out": str(out),
    }
    path = args.json or out / "gpu_check.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(results, indent=2) + "\n")
    logger.info("results: %s (working folder %s)", path, out)
    return EXIT_FAILED if failed else EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
