"""CPU-versus-device agreement of the segmentation network on a small case (part of ``gpu_check.py``).

The same weights and inputs run on the CPU (the reference) and on the device under test:

* **deterministic pass** in float32 with TF32 off: logits and probabilities agree to float32
  rounding; with TF32 on (torch's default for cuDNN convolutions) to a looser bound;
* **MC dropout with identical masks**: Dropout2d layers are swapped for layers applying masks drawn
  on the CPU, so the T-sample mean must agree as the deterministic pass does;
* **MC dropout with the device's own generator** (the project's ``predict``): masks differ, so the
  check is statistical. Two CPU runs with different seeds and one device run estimate the same
  expectation; the device's distance to CPU run A must be like CPU run B's distance to A (RMS ratio),
  and the mean BALD (mutual information) must match (ratio). Dropout off on the device, one mask for
  all T samples or a wrong rate move these ratios far from 1;
* **one training step** (identical masks): loss, gradients and the AdamW update agree;
* **the project's Lightning ``fit``** runs a few steps on the device and gives finite weights and
  validation metrics (its ``deterministic=True`` trainer refuses CUDA kernels without a
  deterministic implementation: this is where such a kernel shows up).

Each check returns a :class:`Check` with the measured value, the bound and whether it held.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ippal.acquisition.uncertainty import BALD
from ippal.learning.erfnet import ERFNet
from ippal.learning.inference import EPS, InferenceConfig, entropy, predict, to_input

NUM_CLASSES = 6
IGNORE = 255


@dataclass(frozen=True)
class Tolerances:
    """Bounds of the agreement checks (measured margins in docs/benchmarks.md, "GPU check")."""

    strict_rel_logits: float = 1e-4
    """max |logit_dev - logit_cpu| / max |logit_cpu|, float32 with TF32 off (float32 vs float64 on a
    CPU differs by ~1e-6 here)."""
    strict_probs: float = 1e-4
    """max |p_dev - p_cpu| of the softmax, TF32 off."""
    tf32_rel_logits: float = 1e-2
    """The same with TF32 on (10-bit mantissa in the convolutions' products; emulated on a CPU it gives
    ~4e-4)."""
    tf32_probs: float = 1e-3
    mc_rms_ratio: tuple[float, float] = (0.55, 1.8)
    """RMS(mean_dev - mean_cpuA) / RMS(mean_cpuB - mean_cpuA): about 1 when the device samples the
    same distribution (seed-to-seed spread on the CPU in docs/benchmarks.md)."""
    mc_bald_ratio: tuple[float, float] = (0.85, 1.18)
    """mean BALD on the device / on the CPU."""
    step_rel_loss: float = 1e-4
    """|loss_dev - loss_cpu| / loss_cpu."""
    step_error_factor: float = 10.0
    """Gradients and the AdamW update: the device's float32 error against the CPU's float64 result may
    be at most this multiple of the CPU's own float32 error (plus ``step_error_floor``). Backpropagation
    through training-mode BatchNorm is ill-conditioned: float32 gradients of this network differ from
    float64 ones by 1e-5 to 5e-2 depending on the weights, so a fixed bound would be either loose or
    wrong; the first AdamW step, nearly lr * sign(g), flips entries within rounding of 0."""
    step_error_floor: float = 1e-5


@dataclass
class Check:
    """One row of the check's table."""

    part: str
    name: str
    value: str
    bound: str
    ok: bool | None
    """True / False: passed / failed; None: a measurement without a bound."""


@dataclass(frozen=True)
class SmallCase:
    """The inputs of the agreement checks: uint8 images (B, H, W, 3), labels (B, H, W), a network."""

    images: np.ndarray
    labels: np.ndarray
    network: nn.Module


# --------------------------------------------------------------------------- set-up


def make_case(px: int, batch: int, seed: int, warm_steps: int = 20) -> SmallCase:
    """Piecewise-constant colour images (plus pixel noise) labelled by their colour, and a full-width ERFNet
    (p = 0.5, as ``model=erfnet_full``) trained ``warm_steps`` AdamW steps on them on the CPU, so that
    weights and BatchNorm statistics are not those of a fresh initialisation."""
    rng = np.random.default_rng(seed)
    cells = max(2, px // 8)
    coarse = rng.integers(0, 256, (batch, cells, cells, 3), dtype=np.uint8)
    blocks = coarse.repeat(px // cells, 1).repeat(px // cells, 2)[:, :px, :px].astype(np.float64)
    projection = np.random.default_rng(seed + 1).normal(size=(3, NUM_CLASSES))
    labels = np.argmax(blocks @ projection, axis=-1).astype(np.uint8)
    # Pixel noise: without it max pooling meets exact ties, whose winner (and so the gradient's path)
    # flips with the last bit of the arithmetic.
    images = np.clip(blocks + rng.normal(0.0, 8.0, blocks.shape), 0, 255).round().astype(np.uint8)
    labels[:, :2, :] = IGNORE  # a strip of ignored pixels, as eroded boundaries in real labels
    torch.manual_seed(seed)
    net = ERFNet(NUM_CLASSES, width=1.0, dropout=0.5)
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3)
    x, y = to_input(images), torch.from_numpy(labels).long()
    net.train()
    for _ in range(warm_steps):
        loss = F.cross_entropy(net(x), y, ignore_index=IGNORE)
        opt.zero_grad()
        loss.backward()
        opt.step()
    return SmallCase(images, labels, net.eval())


@contextmanager
def tf32(allowed: bool) -> Iterator[None]:
    """cuDNN convolutions with TF32 allowed or not (torch's default: allowed); restored afterwards."""
    with torch.backends.cudnn.flags(enabled=True, allow_tf32=allowed):
        yield


class FixedDropout(nn.Module):
    """Stands in for a Dropout2d: multiplies by ``mask`` (N, C, 1, 1), set before each forward."""

    def __init__(self, p: float) -> None:
        super().__init__()
        self.p = float(p)
        self.mask: torch.Tensor | None = None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.mask is None:
            raise RuntimeError("FixedDropout: no mask set (call set_masks first)")
        return x * self.mask


def with_fixed_dropout(network: nn.Module) -> nn.Module:
    """A copy of ``network`` whose Dropout2d layers (p > 0) are :class:`FixedDropout` layers."""
    net = copy.deepcopy(network)
    for module in list(net.modules()):
        for name, child in list(module.named_children()):
            if isinstance(child, nn.Dropout2d) and child.p > 0:
                setattr(module, name, FixedDropout(child.p))
    return net


def dropout_layers(network: nn.Module) -> list[FixedDropout]:
    return [m for m in network.modules() if isinstance(m, FixedDropout)]


def draw_masks(network: nn.Module, n: int, gen: torch.Generator) -> list[torch.Tensor]:
    """Channel masks for every FixedDropout of ``network`` for a batch of ``n``: kept channels scaled
    by 1 / (1 - p), as Dropout2d does. Drawn on the CPU from ``gen``."""
    masks = []
    for layer in dropout_layers(network):
        channels = _channels_before(network, layer)
        keep = torch.rand(n, channels, 1, 1, generator=gen) >= layer.p
        masks.append(keep.float() / (1.0 - layer.p))
    return masks


def _channels_before(network: nn.Module, layer: FixedDropout) -> int:
    """Channels of the feature map a dropout layer sees (the preceding BatchNorm's)."""
    previous = None
    for module in network.modules():
        if module is layer:
            break
        if isinstance(module, nn.BatchNorm2d):
            previous = module
    assert previous is not None, "a dropout layer without a preceding BatchNorm"
    return previous.num_features


def set_masks(network: nn.Module, masks: list[torch.Tensor], device: torch.device) -> None:
    for layer, mask in zip(dropout_layers(network), masks, strict=True):
        layer.mask = mask.to(device)


# --------------------------------------------------------------------------- comparisons


def _rel(a: torch.Tensor, b: torch.Tensor) -> float:
    """max |a - b| / max |b| (b the CPU reference)."""
    return float((a - b).abs().max() / b.abs().max().clamp_min(1e-30))


def deterministic_logits(
    network: nn.Module, images: np.ndarray, device: torch.device, dtype: torch.dtype = torch.float32
) -> torch.Tensor:
    """Eval-mode logits (B, K, H, W) of a copy of ``network`` on ``device`` in ``dtype`` (float64, CPU)."""
    net = copy.deepcopy(network).to(device=device, dtype=dtype).eval()
    with torch.inference_mode():
        return net(to_input(images, device).to(dtype)).double().cpu()


def deterministic_pass(
    case: SmallCase, device: torch.device, allow_tf32: bool, tol: Tolerances, device_network: nn.Module | None = None
) -> list[Check]:
    """Eval-mode logits and probabilities of the same weights on the CPU and on ``device``.

    ``device_network`` replaces the network on the device side (tests pass a broken one).
    """
    ref = deterministic_logits(case.network, case.images, torch.device("cpu"))
    with tf32(allow_tf32):
        out = deterministic_logits(case.network if device_network is None else device_network, case.images, device)
    rel = _rel(out, ref)
    dp = float((torch.softmax(out, 1) - torch.softmax(ref, 1)).abs().max())
    agree = float((out.argmax(1) == ref.argmax(1)).float().mean())
    label = "TF32 on (torch default)" if allow_tf32 else "float32, TF32 off"
    rel_tol, p_tol = (tol.tf32_rel_logits, tol.tf32_probs) if allow_tf32 else (tol.strict_rel_logits, tol.strict_probs)
    return [
        Check("agreement", f"deterministic pass, {label}: logits", f"rel {rel:.2e}", f"<= {rel_tol:g}", rel <= rel_tol),
        Check(
            "agreement",
            f"deterministic pass, {label}: probabilities",
            f"max abs {dp:.2e}, labels agree {agree:.4f}",
            f"<= {p_tol:g}",
            dp <= p_tol,
        ),
    ]


def fixed_mask_mc_mean(
    network: nn.Module,
    images: np.ndarray,
    samples: int,
    seed: int,
    device: torch.device,
    dtype: torch.dtype = torch.float32,
) -> torch.Tensor:
    """Mean softmax (B, K, H, W) over ``samples`` passes with masks drawn on the CPU from ``seed``
    (float64, CPU)."""
    net = with_fixed_dropout(network).to(device=device, dtype=dtype).eval()
    gen = torch.Generator().manual_seed(seed)
    x = to_input(images, device).to(dtype)
    total = torch.zeros(x.shape[0], NUM_CLASSES, *x.shape[2:], dtype=torch.float64)
    with torch.inference_mode():
        for _ in range(samples):
            set_masks(net, [m.to(dtype) for m in draw_masks(net, x.shape[0], gen)], device)
            total += torch.softmax(net(x), 1).double().cpu()
    return total / samples


def mc_identical_masks(
    case: SmallCase, device: torch.device, samples: int, tol: Tolerances, device_network: nn.Module | None = None
) -> list[Check]:
    on_device = case.network if device_network is None else device_network
    cpu = fixed_mask_mc_mean(case.network, case.images, samples, 11, torch.device("cpu"))
    with tf32(False):
        dev = fixed_mask_mc_mean(on_device, case.images, samples, 11, device)
    dp = float((dev - cpu).abs().max())
    return [
        Check(
            "agreement",
            f"MC dropout T={samples}, identical masks: mean probabilities",
            f"max abs {dp:.2e}",
            f"<= {tol.strict_probs:g}",
            dp <= tol.strict_probs,
        )
    ]


@dataclass(frozen=True)
class McStatistics:
    rms_ratio: float
    """RMS(mean_dev - mean_A) / RMS(mean_B - mean_A)."""
    bald_ratio: float
    """mean BALD on the device / mean BALD of CPU run A."""
    bald_cpu: float


def mc_statistics(
    case: SmallCase,
    device: torch.device,
    samples: int,
    seeds: tuple[int, int, int] = (1, 2, 3),
    device_network: nn.Module | None = None,
) -> McStatistics:
    """The project's MC-dropout ``predict`` on the CPU with seeds A and B and on ``device`` with seed C.

    ``device_network`` replaces the network on the device side (tests pass a broken one).
    """
    config = InferenceConfig("mc_dropout", samples=samples, chunk_size=100)

    def run(network: nn.Module, dev: torch.device, seed: int):
        torch.manual_seed(seed)
        pred = predict([copy.deepcopy(network)], case.images, config, BALD.needs, device=dev)
        assert pred.mean_entropy is not None
        return pred.probs.double(), (entropy(pred.probs.double()) - pred.mean_entropy.double()).clamp_min(0)

    mean_a, bald_a = run(case.network, torch.device("cpu"), seeds[0])
    mean_b, _ = run(case.network, torch.device("cpu"), seeds[1])
    mean_c, bald_c = run(device_network if device_network is not None else case.network, device, seeds[2])
    spread = float((mean_b - mean_a).pow(2).mean().sqrt())
    distance = float((mean_c - mean_a).pow(2).mean().sqrt())
    bald_cpu = float(bald_a.mean())
    return McStatistics(distance / max(spread, EPS), float(bald_c.mean()) / max(bald_cpu, EPS), bald_cpu)


def mc_device_rng(
    case: SmallCase, device: torch.device, samples: int, tol: Tolerances, device_network: nn.Module | None = None
) -> list[Check]:
    stats = mc_statistics(case, device, samples, device_network=device_network)
    lo, hi = tol.mc_rms_ratio
    blo, bhi = tol.mc_bald_ratio
    return [
        Check(
            "agreement",
            f"MC dropout T={samples}, device RNG (predict): distance to CPU / CPU seed-to-seed",
            f"{stats.rms_ratio:.3f}",
            f"in [{lo:g}, {hi:g}]",
            lo <= stats.rms_ratio <= hi,
        ),
        Check(
            "agreement",
            f"MC dropout T={samples}, device RNG (predict): mean BALD device / CPU",
            f"{stats.bald_ratio:.3f} (CPU {stats.bald_cpu:.2e} nats)",
            f"in [{blo:g}, {bhi:g}]",
            blo <= stats.bald_ratio <= bhi,
        ),
    ]


@dataclass(frozen=True)
class StepResult:
    loss: float
    grads: torch.Tensor
    """All parameter gradients, flattened (float64, CPU)."""
    update: torch.Tensor
    """The AdamW update of all parameters and BatchNorm statistics, flattened (float64, CPU)."""


def training_step(
    network: nn.Module,
    case: SmallCase,
    device: torch.device,
    lr: float = 5e-4,
    seed: int = 5,
    dtype: torch.dtype = torch.float32,
) -> StepResult:
    """One training step as the project's ``SegmentationModule`` takes it (class-weighted cross-entropy
    with the ignore index, AdamW with the paper's weight decay) with masks drawn on the CPU."""
    from ippal.learning.training import class_weights, paper_weight_decay

    net = with_fixed_dropout(network).to(device=device, dtype=dtype).train()
    before = {k: v.detach().double().cpu().clone() for k, v in net.state_dict().items() if v.is_floating_point()}
    weights = class_weights(case.labels, NUM_CLASSES, IGNORE, "inverse_sqrt")
    assert weights is not None
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=paper_weight_decay(0.5, len(case.images)))
    masks = draw_masks(net, len(case.images), torch.Generator().manual_seed(seed))
    set_masks(net, [m.to(dtype) for m in masks], device)
    x = to_input(case.images, device).to(dtype)
    y = torch.from_numpy(case.labels).long().to(device)
    loss = F.cross_entropy(net(x), y, weight=weights.to(device=device, dtype=dtype), ignore_index=IGNORE)
    opt.zero_grad()
    loss.backward()
    grads = torch.cat([p.grad.detach().double().cpu().flatten() for p in net.parameters()])
    opt.step()
    after = {k: v.detach().double().cpu() for k, v in net.state_dict().items() if k in before}
    update = torch.cat([(after[k] - before[k]).flatten() for k in before])
    return StepResult(float(loss.detach()), grads, update)


def training_step_agreement(
    case: SmallCase,
    device: torch.device,
    tol: Tolerances,
    device_network: nn.Module | None = None,
    device_lr: float | None = None,
) -> list[Check]:
    """The step on the device against the CPU in float64 and float32 (see ``Tolerances.step_error_factor``).

    ``device_network`` and ``device_lr`` change the device side (tests use them to see the check fail).
    """
    cpu = torch.device("cpu")
    exact = training_step(case.network, case, cpu, dtype=torch.float64)
    ref = training_step(case.network, case, cpu)
    with tf32(False):
        on_device = case.network if device_network is None else device_network
        dev = training_step(on_device, case, device, **({"lr": device_lr} if device_lr is not None else {}))
    finite = math.isfinite(dev.loss) and bool(torch.isfinite(dev.update).all() and torch.isfinite(dev.grads).all())
    rel_loss = abs(dev.loss - ref.loss) / max(abs(ref.loss), EPS)
    rows = [
        Check(
            "agreement",
            "training step (identical masks): loss",
            f"{dev.loss:.6f} vs {ref.loss:.6f} (rel {rel_loss:.1e})",
            f"<= {tol.step_rel_loss:g}",
            finite and rel_loss <= tol.step_rel_loss,
        )
    ]
    for what, get in (("gradients", lambda r: r.grads), ("AdamW update", lambda r: r.update)):
        e_cpu = float((get(ref) - get(exact)).norm() / get(exact).norm().clamp_min(EPS))
        e_dev = float((get(dev) - get(exact)).norm() / get(exact).norm().clamp_min(EPS))
        bound = tol.step_error_factor * e_cpu + tol.step_error_floor
        rows.append(
            Check(
                "agreement",
                f"training step: {what}, rel error against CPU float64",
                f"device {e_dev:.1e}, CPU float32 {e_cpu:.1e}",
                f"<= {tol.step_error_factor:g} x CPU + {tol.step_error_floor:g} = {bound:.1e}",
                finite and e_dev <= bound,
            )
        )
    return rows


def lightning_fit(case: SmallCase, device: torch.device, precision: str, steps: int = 4) -> list[Check]:
    """The project's ``fit`` (Lightning, deterministic=True) for a few steps on ``device``."""
    from ippal.core.imageset import ImageSet
    from ippal.learning.models import Checkpoint, NetworkSpec
    from ippal.learning.training import TrainConfig, fit

    spec = NetworkSpec("ippal.learning.erfnet.ERFNet", {"width": 1.0, "dropout": 0.5})
    classes = tuple(f"c{k}" for k in range(NUM_CLASSES))
    checkpoint = Checkpoint(spec, classes, [copy.deepcopy(case.network)])
    records = [{"index": i} for i in range(len(case.images))]
    data = ImageSet(case.images, case.labels, records, {"name": "gpu_check"})
    cfg = TrainConfig(
        batch_size=max(1, len(case.images) // 2),
        max_steps=steps,
        val_every_steps=max(1, steps // 2),
        accelerator="gpu" if device.type == "cuda" else "cpu",
        precision=precision,
    )
    started = time.perf_counter()
    result = fit(checkpoint, data, data, cfg, IGNORE, seed=0, dropout=0.5, label="gpu_check fit")
    seconds = time.perf_counter() - started
    finite = all(bool(torch.isfinite(v).all()) for v in result.checkpoint.members[0].state_dict().values())
    miou = float(result.best["miou"])
    return [
        Check(
            "agreement",
            f"Lightning fit on {device.type} ({cfg.accelerator}, {precision}, deterministic=True): {steps} steps",
            f"{result.steps} steps in {seconds:.1f} s, val mIoU {miou:.3f}, weights finite: {finite}",
            "runs; finite",
            finite and math.isfinite(miou) and result.steps == steps,
        )
    ]


CheckFn = Callable[[], list[Check]]


def agreement_checks(
    device: torch.device,
    px: int,
    batch: int,
    samples: int,
    precision: str,
    warm_steps: int = 20,
    tol: Tolerances = Tolerances(),
) -> Iterator[tuple[str, CheckFn]]:
    """(name, callable returning its rows) of every agreement check, in the order they run."""
    case = make_case(px, batch, seed=0, warm_steps=warm_steps)
    yield "deterministic pass, TF32 off", lambda: deterministic_pass(case, device, False, tol)
    yield "deterministic pass, TF32 on", lambda: deterministic_pass(case, device, True, tol)
    yield "MC dropout, identical masks", lambda: mc_identical_masks(case, device, samples, tol)
    yield "MC dropout, device RNG", lambda: mc_device_rng(case, device, samples, tol)
    yield "training step", lambda: training_step_agreement(case, device, tol)
    yield "Lightning fit", lambda: lightning_fit(case, device, precision)
