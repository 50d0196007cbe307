"""The texture restorer: a tidy mask and the messy image -> the tidy table's RGB (a swapping autoencoder)."""

from __future__ import annotations

import torch
from torch import nn

from fetch_tidy.imagine.networks.swapping import StructureEncoder, SwapGenerator, TextureEncoder
from fetch_tidy.imagine.networks.tensors import one_hot, to_signed, to_unit
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES


class TextureRestorer(nn.Module):
    """Swapping-autoencoder generator: tidy mask (B, H, W) + messy RGB (B, 3, H, W) -> tidy RGB in [0, 1]."""

    def __init__(self, s_ch: int = 32, t_ch: int = 64, ch: int = 64) -> None:
        super().__init__()
        c = NUM_SEG_CLASSES
        self.structure = StructureEncoder(c, s_ch=s_ch)
        self.texture = TextureEncoder(3, t_ch=t_ch)
        self.generator = SwapGenerator(s_ch, t_ch, c, ch=ch)

    def paint(self, mask: torch.Tensor, texture: torch.Tensor) -> torch.Tensor:
        """RGB in [-1, 1] from a mask (ids) and a texture code."""
        m = one_hot(mask)
        return self.generator(self.structure(m), texture, m)

    def forward(self, mask: torch.Tensor, rgb: torch.Tensor) -> torch.Tensor:
        return to_unit(self.paint(mask, self.texture(to_signed(rgb))))
