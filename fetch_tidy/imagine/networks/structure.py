"""Swapping-autoencoder-style encoder (structure code + texture code) and the structural (latent) discriminator.

The structure code is a low-resolution spatial tensor (where things are); the texture code a
vector (what they look like). The arrangement objective's structural loss (thesis, eq. 10)
compares structure codes: a discriminator conditioned on the messy input's structure code
tells the ground-truth tidy mask's structure code from the generated one's.
"""

from __future__ import annotations

import torch
from torch import nn


class StructureTextureEncoder(nn.Module):
    """Encode an image or mask into a structure code (``s_ch``, H/8, W/8) and a texture code (``t_ch``,).

    Args:
        in_ch: input channels.
        ch: channels of the first layer (doubling at each of three stride-2 layers).
        s_ch / t_ch: channels of the structure code and length of the texture code.
    """

    def __init__(self, in_ch: int, ch: int = 16, s_ch: int = 8, t_ch: int = 64) -> None:
        super().__init__()
        layers: list[nn.Module] = [nn.Conv2d(in_ch, ch, 3, padding=1), nn.LeakyReLU(0.2, True)]
        c = ch
        for _ in range(3):
            layers += [nn.Conv2d(c, c * 2, 3, stride=2, padding=1), nn.LeakyReLU(0.2, True)]
            c *= 2
        self.trunk = nn.Sequential(*layers)
        self.structure = nn.Sequential(nn.Conv2d(c, c, 1), nn.LeakyReLU(0.2, True), nn.Conv2d(c, s_ch, 1))
        self.texture = nn.Sequential(nn.Conv2d(c, t_ch, 3, padding=1), nn.AdaptiveAvgPool2d(1), nn.Flatten())

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.trunk(x)
        return self.structure(h), self.texture(h)


class LatentDiscriminator(nn.Module):
    """Scores a tidy structure code given the messy input's structure code (both (s_ch, h, w)); logits (B,)."""

    def __init__(self, s_ch: int = 8, ch: int = 32) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv2d(2 * s_ch, ch, 3, padding=1),
            nn.LeakyReLU(0.2, True),
            nn.Conv2d(ch, ch, 3, stride=2, padding=1),
            nn.LeakyReLU(0.2, True),
            nn.AdaptiveAvgPool2d(1),
            nn.Flatten(),
            nn.Linear(ch, 1),
        )

    def forward(self, condition: torch.Tensor, code: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([condition, code], dim=1)).squeeze(1)
