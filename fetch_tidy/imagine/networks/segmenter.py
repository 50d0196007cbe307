"""The segmenter: a camera image -> class scores per pixel."""

from __future__ import annotations

import torch
from torch import nn

from fetch_tidy.imagine.networks.tensors import to_signed
from fetch_tidy.imagine.networks.unet import UNet
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES


class Segmenter(nn.Module):
    """RGB (B, 3, H, W) in [0, 1] -> class logits (B, C, H, W)."""

    def __init__(self, ngf: int = 16, depth: int = 4) -> None:
        super().__init__()
        self.net = UNet(3, NUM_SEG_CLASSES, ngf=ngf, depth=depth)

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        return self.net(to_signed(rgb))
