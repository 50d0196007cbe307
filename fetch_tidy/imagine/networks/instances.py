"""The instance network: a semantic mask -> one heatmap peak per object (the learned counter)."""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from fetch_tidy.imagine.networks.tensors import one_hot
from fetch_tidy.imagine.networks.tokens import coord_planes
from fetch_tidy.imagine.networks.unet import UNet
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES, SEG_FIRST_OBJECT


class InstanceNet(nn.Module):
    """Semantic mask (B, H, W) -> object-centre heatmap logits (B, n object classes, H, W).

    A CenterNet-style instance stage: one heatmap per object class, peaking at the centre of each
    object of that class (the centroid of its visible pixels), so objects of one class that touch
    in the image, one blob to connected components, are told apart by their shape. It reads the
    mask alone (with the pixel coordinates: perspective changes an object's size across the
    image), so the same network counts a segmented messy image, an imagined tidy mask or a true one.
    """

    def __init__(self, ngf: int = 8, depth: int = 3) -> None:
        super().__init__()
        self.net = UNet(NUM_SEG_CLASSES + 2, NUM_SEG_CLASSES - SEG_FIRST_OBJECT, ngf=ngf, depth=depth)
        assert self.net.head.bias is not None
        nn.init.constant_(self.net.head.bias, -2.19)  # CenterNet's prior: a pixel is a centre with p = 0.1

    def forward(self, mask: torch.Tensor) -> torch.Tensor:
        b, h, w = mask.shape
        out = self.net(torch.cat([one_hot(mask), coord_planes(b, h, w, mask.device)], 1))
        assert isinstance(out, torch.Tensor)
        return out


def heatmap_peaks(logits: torch.Tensor, threshold: float = 0.5) -> list[list[tuple[int, float, float]]]:
    """Object centres of heatmap logits (B, n classes, H, W): per image, (class id, x, y) pixels of
    every local maximum (3x3) whose probability is at least ``threshold``."""
    prob = torch.sigmoid(logits)
    peak = (prob == F.max_pool2d(prob, 3, stride=1, padding=1)) & (prob >= threshold)
    out: list[list[tuple[int, float, float]]] = [[] for _ in range(len(logits))]
    for i, c, y, x in peak.nonzero().tolist():
        out[i].append((SEG_FIRST_OBJECT + c, float(x), float(y)))
    return out
