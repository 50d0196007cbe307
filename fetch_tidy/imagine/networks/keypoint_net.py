"""The keypoint network: RGB -> cuboid-corner belief maps and affinities (the DOPE-style estimator's)."""

from __future__ import annotations

import torch
from torch import nn

from fetch_tidy.imagine.networks.tensors import to_signed
from fetch_tidy.imagine.networks.unet import UNet


class KeypointNet(nn.Module):
    """RGB (B, 3, H, W) in [0, 1] -> DOPE-style maps (B, 25, H, W): nine belief maps (cuboid corners,
    centroid) and an (x, y) corner-to-centroid field per corner
    (see :mod:`fetch_tidy.perception.keypoint_estimator`)."""

    def __init__(self, ngf: int = 16, depth: int = 4) -> None:
        super().__init__()
        self.net = UNet(3, 25, ngf=ngf, depth=depth)

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        out = self.net(to_signed(rgb))
        assert isinstance(out, torch.Tensor)
        return out
