"""A small U-Net with channel dropout for MC-dropout inference (the CPU default network, ``model=unet``).

Dropout2d follows the double convolutions of the deepest encoder level (1/4 resolution), the
bottleneck (1/8) and the two deepest decoder levels (1/4 and 1/2); the encoder levels at full and half
resolution, whose outputs feed those skip connections, and the last decoder level stay deterministic.
The rate is ``model.dropout`` (conf/model/unet.yaml). Why this placement, and how well BALD from it
ranks misclassified pixels in the training and the target domain, is measured in docs/learning.md
(``benchmarks/model_choice.py``, part 2); the figures live there only, so that they cannot go stale here.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def _double_conv(cin: int, cout: int, dropout: float) -> nn.Sequential:
    layers: list[nn.Module] = [
        nn.Conv2d(cin, cout, 3, padding=1, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
        nn.Conv2d(cout, cout, 3, padding=1, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    ]
    if dropout > 0:
        layers.append(nn.Dropout2d(dropout))
    return nn.Sequential(*layers)


class UNet(nn.Module):
    """Four resolution levels (1, 1/2, 1/4, 1/8); ``base`` channels at full resolution.

    Input ``(B, 3, H, W)`` with H, W divisible by 8; output logits ``(B, K, H, W)``. The bottleneck
    (``base * 8`` channels at 1/8 resolution) serves as the feature map for novelty scores.
    """

    feature_stride = 8

    def __init__(self, num_classes: int, base: int = 16, dropout: float = 0.3) -> None:
        super().__init__()
        b = base
        self.feature_channels = 8 * b
        self.enc1 = _double_conv(3, b, 0.0)
        self.enc2 = _double_conv(b, 2 * b, 0.0)
        self.enc3 = _double_conv(2 * b, 4 * b, dropout)
        self.bottleneck = _double_conv(4 * b, 8 * b, dropout)
        self.up3 = nn.ConvTranspose2d(8 * b, 4 * b, 2, stride=2)
        self.dec3 = _double_conv(8 * b, 4 * b, dropout)
        self.up2 = nn.ConvTranspose2d(4 * b, 2 * b, 2, stride=2)
        self.dec2 = _double_conv(4 * b, 2 * b, dropout)
        self.up1 = nn.ConvTranspose2d(2 * b, b, 2, stride=2)
        self.dec1 = _double_conv(2 * b, b, 0.0)
        self.classifier = nn.Conv2d(b, num_classes, 1)

    def _encode(self, x: torch.Tensor) -> tuple[torch.Tensor, tuple[torch.Tensor, ...]]:
        e1 = self.enc1(x)
        e2 = self.enc2(F.max_pool2d(e1, 2))
        e3 = self.enc3(F.max_pool2d(e2, 2))
        return self.bottleneck(F.max_pool2d(e3, 2)), (e1, e2, e3)

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """Bottleneck features ``(B, 8 * base, H/8, W/8)``."""
        return self._encode(x)[0]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        z, (e1, e2, e3) = self._encode(x)
        return self._decode(z, e1, e2, e3)

    def _decode(self, z: torch.Tensor, e1: torch.Tensor, e2: torch.Tensor, e3: torch.Tensor) -> torch.Tensor:
        d3 = self.dec3(torch.cat([self.up3(z), e3], 1))
        d2 = self.dec2(torch.cat([self.up2(d3), e2], 1))
        d1 = self.dec1(torch.cat([self.up1(d2), e1], 1))
        return self.classifier(d1)

    def mc_prefix(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The dropout-free levels: (e1 (B, base, H, W), e2 (B, 2 base, H/2, W/2)), computed once per image
        under MC dropout (:func:`ippal.learning.inference.mc_split`)."""
        e1 = self.enc1(x)
        return e1, self.enc2(F.max_pool2d(e1, 2))

    def mc_suffix(self, state: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
        """Logits from :meth:`mc_prefix`'s output: ``mc_suffix(mc_prefix(x)) == forward(x)``."""
        e1, e2 = state
        e3 = self.enc3(F.max_pool2d(e2, 2))
        return self._decode(self.bottleneck(F.max_pool2d(e3, 2)), e1, e2, e3)

    def replace_classifier(self, num_classes: int) -> None:
        self.classifier = nn.Conv2d(self.classifier.in_channels, num_classes, 1)
