"""ERFNet (Romera et al., 2017) with a width multiplier and channel dropout for MC-dropout inference.

Encoder: downsampler 3->c1, downsampler c1->c2, 5 x non-bottleneck-1D(c2), downsampler c2->c3,
2 x [non-bottleneck-1D(c3) with dilations 2, 4, 8, 16]. Decoder: transposed convolution c3->c2,
2 x nb1d(c2), transposed convolution c2->c1, 2 x nb1d(c1), transposed convolution c1->classes.
Full width is (c1, c2, c3) = (16, 64, 128), 2.06 M parameters; ``width=0.5`` has 0.52 M.

Dropout2d (whole feature channels) follows every non-bottleneck block it is enabled for; the
encoder's last feature map (c3 channels at 1/8 resolution) is what novelty scores compare.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class Downsampler(nn.Module):
    """3x3 stride-2 convolution concatenated with 2x2 max pooling, then BN and ReLU."""

    def __init__(self, cin: int, cout: int) -> None:
        super().__init__()
        self.conv = nn.Conv2d(cin, cout - cin, 3, stride=2, padding=1, bias=True)
        self.pool = nn.MaxPool2d(2, stride=2)
        self.bn = nn.BatchNorm2d(cout, eps=1e-3)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.bn(torch.cat([self.conv(x), self.pool(x)], 1)))


class NonBottleneck1d(nn.Module):
    """Factorised residual block: 3x1, 1x3, dilated 3x1, dilated 1x3 convolutions, channel dropout."""

    def __init__(self, channels: int, dropout: float, dilation: int) -> None:
        super().__init__()
        c, d = channels, dilation
        self.conv3x1_1 = nn.Conv2d(c, c, (3, 1), padding=(1, 0))
        self.conv1x3_1 = nn.Conv2d(c, c, (1, 3), padding=(0, 1))
        self.bn1 = nn.BatchNorm2d(c, eps=1e-3)
        self.conv3x1_2 = nn.Conv2d(c, c, (3, 1), padding=(d, 0), dilation=(d, 1))
        self.conv1x3_2 = nn.Conv2d(c, c, (1, 3), padding=(0, d), dilation=(1, d))
        self.bn2 = nn.BatchNorm2d(c, eps=1e-3)
        self.dropout = nn.Dropout2d(dropout) if dropout > 0 else nn.Identity()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = F.relu(self.conv3x1_1(x))
        y = F.relu(self.bn1(self.conv1x3_1(y)))
        y = F.relu(self.conv3x1_2(y))
        y = self.dropout(self.bn2(self.conv1x3_2(y)))
        return F.relu(y + x)


class Upsampler(nn.Module):
    def __init__(self, cin: int, cout: int) -> None:
        super().__init__()
        self.conv = nn.ConvTranspose2d(cin, cout, 3, stride=2, padding=1, output_padding=1)
        self.bn = nn.BatchNorm2d(cout, eps=1e-3)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.bn(self.conv(x)))


class ERFNet(nn.Module):
    """ERFNet segmentation network.

    Args:
        num_classes: K output channels (logits).
        width: channel multiplier (1.0 = the original 16/64/128 channels).
        dropout: Dropout2d rate p after each non-bottleneck block of the encoder; active at test time
            under MC dropout.
        decoder_dropout: also apply ``dropout`` in the decoder's non-bottleneck blocks (as the
            Bayesian ERFNet of the paper does).

    Input ``(B, 3, H, W)`` with H, W divisible by 8, values in [0, 1]; output logits ``(B, K, H, W)``.
    """

    feature_stride = 8

    def __init__(
        self, num_classes: int, width: float = 1.0, dropout: float = 0.3, decoder_dropout: bool = True
    ) -> None:
        super().__init__()
        c1, c2, c3 = (max(4, round(c * width)) for c in (16, 64, 128))
        self.feature_channels = c3
        p_dec = dropout if decoder_dropout else 0.0
        self.encoder = nn.Sequential(
            Downsampler(3, c1),
            Downsampler(c1, c2),
            *[NonBottleneck1d(c2, dropout, 1) for _ in range(5)],
            Downsampler(c2, c3),
            *[NonBottleneck1d(c3, dropout, d) for _ in range(2) for d in (2, 4, 8, 16)],
        )
        self.decoder_body = nn.Sequential(
            Upsampler(c3, c2),
            NonBottleneck1d(c2, p_dec, 1),
            NonBottleneck1d(c2, p_dec, 1),
            Upsampler(c2, c1),
            NonBottleneck1d(c1, p_dec, 1),
            NonBottleneck1d(c1, p_dec, 1),
        )
        self.classifier = nn.ConvTranspose2d(c1, num_classes, 2, stride=2)

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """Encoder features ``(B, C, H/8, W/8)``."""
        return self.encoder(x)

    def decode(self, features: torch.Tensor) -> torch.Tensor:
        return self.classifier(self.decoder_body(features))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.decode(self.encode(x))

    def mc_prefix(self, x: torch.Tensor) -> torch.Tensor:
        """The two downsamplers before the first (dropout) block, ``(B, c2, H/4, W/4)``: computed once per
        image under MC dropout (:func:`ippal.learning.inference.mc_split`)."""
        return self.encoder[:2](x)

    def mc_suffix(self, state: torch.Tensor) -> torch.Tensor:
        """Logits from :meth:`mc_prefix`'s output: ``mc_suffix(mc_prefix(x)) == forward(x)``."""
        return self.decode(self.encoder[2:](state))

    def replace_classifier(self, num_classes: int) -> None:
        """A freshly initialised output layer for another class set (transfer to a new domain)."""
        cin = self.classifier.in_channels
        self.classifier = nn.ConvTranspose2d(cin, num_classes, 2, stride=2)
