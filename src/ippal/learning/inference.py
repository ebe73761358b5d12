"""Bayesian inference: deterministic passes, MC dropout (T samples as batches) and deep ensembles.

All three return a :class:`Prediction` with what the caller asks for (:class:`Needs`, which every
acquisition function declares) without keeping the T probability tensors: the mean class
probabilities (always), the mean over samples of the per-sample entropy (so BALD = H[mean] - mean H
needs no second pass) and the encoder features.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from ippal.learning.config import InferenceConfig
from ippal.learning.precision import warn_if_slow

EPS = 1e-8


@dataclass(frozen=True)
class Needs:
    """What a consumer reads from a :class:`Prediction` besides the mean probabilities (always computed).

    Attributes:
        mean_entropy: the per-sample statistic ``Prediction.mean_entropy`` (mean over the T samples of
            each sample's entropy).
        features: the encoder features ``Prediction.features`` (of a deterministic pass).
        min_samples: the fewest samples T the consumer is defined for (BALD: 2, since a single pass has
            no epistemic part); checked against the inference method by :func:`sample_count`.
    """

    mean_entropy: bool = False
    features: bool = False
    min_samples: int = 1


def sample_count(config: InferenceConfig, members: int) -> int:
    """T, the number of samples ``config`` draws per image from a checkpoint of ``members`` networks."""
    if config.method == "ensemble":
        return members
    return config.samples if config.method == "mc_dropout" else 1


@dataclass
class Prediction:
    """Per-pixel predictive statistics of a batch.

    Attributes:
        probs: (B, K, H, W) mean class probabilities.
        mean_entropy: (B, H, W) mean over samples of each sample's entropy (nats); equals the entropy
            of ``probs`` for a single deterministic pass. None unless asked for (``Needs.mean_entropy``).
        features: (B, C, H/8, W/8) encoder features of a deterministic pass; None unless asked for.
        samples: T, the number of stochastic passes or ensemble members (1 for deterministic).
    """

    probs: torch.Tensor
    mean_entropy: torch.Tensor | None
    features: torch.Tensor | None
    samples: int

    @property
    def labels(self) -> torch.Tensor:
        """(B, H, W) arg-max class."""
        return self.probs.argmax(1)


def entropy(probs: torch.Tensor, dim: int = 1) -> torch.Tensor:
    """Shannon entropy in nats along ``dim``."""
    return -(probs * torch.log(probs + EPS)).sum(dim)


def to_input(images: np.ndarray | torch.Tensor, device: torch.device | str = "cpu") -> torch.Tensor:
    """uint8 (B, H, W, 3) RGB -> float (B, 3, H, W) in [0, 1]."""
    t = torch.as_tensor(images)
    if t.dtype == torch.uint8:
        t = t.permute(0, 3, 1, 2).float().div_(255.0)
    return t.to(device)


@contextlib.contextmanager
def mc_dropout_mode(model: nn.Module) -> Iterator[nn.Module]:
    """Evaluation mode (BatchNorm uses running statistics) with dropout layers sampling."""
    was_training = model.training
    model.eval()
    dropouts = [m for m in model.modules() if isinstance(m, nn.modules.dropout._DropoutNd)]
    for m in dropouts:
        m.train()
    try:
        yield model
    finally:
        model.train(was_training)
        if not was_training:
            for m in dropouts:
                m.eval()


@contextlib.contextmanager
def compute_layout(members: Sequence[nn.Module], config: InferenceConfig) -> Iterator[None]:
    """Members in channels-last layout for the duration (``config.channels_last``), then back."""
    if not config.channels_last:
        yield
        return
    for m in members:
        m.to(memory_format=torch.channels_last)
    try:
        yield
    finally:
        for m in members:
            m.to(memory_format=torch.contiguous_format)


def autocast(config: InferenceConfig, device: torch.device) -> contextlib.AbstractContextManager:
    """bfloat16 autocast on ``device`` for ``precision: bf16-mixed``; nothing for ``32-true``."""
    warn_if_slow(config.precision, device.type, "inference.precision")
    return torch.autocast(device.type, dtype=torch.bfloat16, enabled=config.precision == "bf16-mixed")


def mc_split(model: nn.Module) -> tuple[Callable[[torch.Tensor], object], Callable[[object], torch.Tensor]]:
    """(prefix, suffix) with ``suffix(prefix(x)) == model(x)``, the prefix free of dropout.

    Networks that define ``mc_prefix`` / ``mc_suffix`` (the layers before their first dropout, and the
    rest) let MC dropout compute the deterministic prefix once per image instead of once per sample;
    for others the prefix is the identity.
    """
    prefix = getattr(model, "mc_prefix", None)
    suffix = getattr(model, "mc_suffix", None)
    if callable(prefix) and callable(suffix):
        return prefix, suffix
    return (lambda x: x), model


def repeat_state(state: object, repeats: int) -> object:
    """Each image's prefix output (a tensor or tuple of tensors, batch first) ``repeats`` times, adjacent."""
    if isinstance(state, tuple):
        return tuple(t.repeat_interleave(repeats, dim=0) for t in state)
    assert isinstance(state, torch.Tensor)
    return state.repeat_interleave(repeats, dim=0)


def has_dropout(model: nn.Module) -> bool:
    return any(isinstance(m, nn.modules.dropout._DropoutNd) and m.p > 0 for m in model.modules())


@torch.inference_mode()
def _accumulate(
    model: nn.Module,
    x: torch.Tensor,
    repeats: int,
    chunk: int,
    with_entropy: bool,
    precision: contextlib.AbstractContextManager | None = None,
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Mean probabilities and (if ``with_entropy``) mean entropies of ``repeats`` passes of ``model``.

    Each forward batch holds at most ``chunk`` images x repeats (the repeats of an image are adjacent,
    so Dropout2d draws an independent mask for each). With several repeats the dropout-free prefix of
    the network (:func:`mc_split`) runs once per image and only the rest once per sample: the masks
    drawn, in order and shape, are those of full passes. ``precision`` wraps the forward passes
    (:func:`autocast`); probabilities and statistics are float32.
    """
    prefix, suffix = mc_split(model) if repeats > 1 else ((lambda t: t), model)
    images_per_batch = max(1, chunk // repeats)
    probs_out, entropy_out = [], []
    for start in range(0, x.shape[0], images_per_batch):
        xs = x[start : start + images_per_batch]
        n = xs.shape[0]
        repeats_per_pass = max(1, min(repeats, chunk // n))
        prob_sum: torch.Tensor | float = 0.0
        entropy_sum: torch.Tensor | float = 0.0
        with precision if precision is not None else contextlib.nullcontext():
            state = prefix(xs)
        for done in range(0, repeats, repeats_per_pass):
            r = min(repeats_per_pass, repeats - done)
            with precision if precision is not None else contextlib.nullcontext():
                logits = suffix(repeat_state(state, r))
            p = torch.softmax(logits.float(), dim=1)
            p = p.view(n, r, *p.shape[1:])
            prob_sum = prob_sum + p.sum(1)
            if with_entropy:
                entropy_sum = entropy_sum + entropy(p, dim=2).sum(1)
        probs_out.append(prob_sum / repeats)
        entropy_out.append(entropy_sum / repeats)
    return torch.cat(probs_out), torch.cat(entropy_out) if with_entropy else None


@torch.inference_mode()
def encoder_features(model: nn.Module, x: torch.Tensor, chunk: int = 64) -> torch.Tensor:
    """Deterministic encoder features (B, C, H/8, W/8)."""
    was_training = model.training
    model.eval()
    try:
        return torch.cat([model.encode(x[i : i + chunk]) for i in range(0, x.shape[0], chunk)])
    finally:
        model.train(was_training)


def predict(
    members: Sequence[nn.Module],
    images: np.ndarray | torch.Tensor,
    config: InferenceConfig,
    needs: Needs = Needs(),
    device: torch.device | str | None = None,
) -> Prediction:
    """Predictive statistics of ``images`` (uint8 (B, H, W, 3) or float (B, 3, H, W)).

    ``mc_dropout`` uses the first member with dropout sampling, ``ensemble`` all members (one
    deterministic pass each), ``deterministic`` one pass of the first member. Computes the mean
    probabilities and exactly what ``needs`` asks for beyond them. Runs on ``device`` (default:
    ``config.device``); the returned tensors are on the CPU.
    """
    device = torch.device(device) if device is not None else config.torch_device()
    for m in members:
        m.to(device)
    x = to_input(images, device)
    if config.channels_last:
        x = x.contiguous(memory_format=torch.channels_last)
    with_entropy = needs.mean_entropy
    chunk = config.chunk_size
    with compute_layout(members, config):
        if config.method == "ensemble":
            if len(members) < 2:
                raise ValueError(f"inference method 'ensemble' needs at least 2 members, got {len(members)}")
            sums = [_accumulate(m.eval(), x, 1, chunk, with_entropy, autocast(config, device)) for m in members]
            probs = sum(s[0] for s in sums) / len(members)
            mean_entropy = sum(s[1] for s in sums) / len(members) if with_entropy else None
        elif config.method == "mc_dropout":
            model = members[0]
            if not has_dropout(model):
                raise ValueError("inference method 'mc_dropout' needs a network with dropout (model.dropout > 0)")
            with mc_dropout_mode(model):
                probs, mean_entropy = _accumulate(
                    model, x, config.samples, chunk, with_entropy, autocast(config, device)
                )
        else:
            probs, mean_entropy = _accumulate(members[0].eval(), x, 1, chunk, with_entropy, autocast(config, device))
        features = None
        if needs.features:
            with autocast(config, device):
                features = encoder_features(members[0], x, chunk).float().cpu()
    return Prediction(
        probs.cpu(), None if mean_entropy is None else mean_entropy.cpu(), features, sample_count(config, len(members))
    )
