"""Swapping-autoencoder-style texture reconstruction: a structure code from a (tidy) semantic mask,
a texture code from an RGB image, a generator that paints the structure with the texture, and
the patch co-occurrence discriminator.

The structure comes from a mask here (the arrangement stage imagines the tidy *mask*), the
texture from the messy RGB: what the objects, the table and the light look like.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F


class TextureEncoder(nn.Module):
    """RGB image -> texture code (``t_ch``,): strided convolutions and global average pooling."""

    def __init__(self, in_ch: int = 3, ch: int = 16, t_ch: int = 64) -> None:
        super().__init__()
        layers: list[nn.Module] = [nn.Conv2d(in_ch, ch, 3, padding=1), nn.LeakyReLU(0.2, True)]
        c = ch
        for _ in range(4):
            layers += [nn.Conv2d(c, min(2 * c, 128), 3, stride=2, padding=1), nn.LeakyReLU(0.2, True)]
            c = min(2 * c, 128)
        layers += [nn.Conv2d(c, t_ch, 1), nn.AdaptiveAvgPool2d(1), nn.Flatten()]
        self.net = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class StructureEncoder(nn.Module):
    """Mask (one-hot) -> structure code (``s_ch``, H/4, W/4)."""

    def __init__(self, in_ch: int, ch: int = 32, s_ch: int = 32) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv2d(in_ch, ch, 3, padding=1),
            nn.LeakyReLU(0.2, True),
            nn.Conv2d(ch, ch, 3, stride=2, padding=1),
            nn.LeakyReLU(0.2, True),
            nn.Conv2d(ch, ch, 3, stride=2, padding=1),
            nn.LeakyReLU(0.2, True),
            nn.Conv2d(ch, s_ch, 1),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class ModulatedBlock(nn.Module):
    """Conv + instance norm whose scale and shift come from the texture code (AdaIN), + skip."""

    def __init__(self, ch: int, t_ch: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(ch, ch, 3, padding=1)
        self.conv2 = nn.Conv2d(ch, ch, 3, padding=1)
        self.affine = nn.Linear(t_ch, 4 * ch)

    def forward(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        g1, b1, g2, b2 = self.affine(t)[:, :, None, None].chunk(4, dim=1)
        h = F.leaky_relu(F.instance_norm(self.conv1(x)) * (1 + g1) + b1, 0.2)
        h = F.instance_norm(self.conv2(h)) * (1 + g2) + b2
        return F.leaky_relu(x + h, 0.2)


class SwapGenerator(nn.Module):
    """(structure code at H/4, texture code) -> RGB in [-1, 1] at full size.

    The full-resolution mask also enters the last two levels, so object outlines stay sharp.
    """

    def __init__(self, s_ch: int, t_ch: int, mask_ch: int, ch: int = 64) -> None:
        super().__init__()
        self.inp = nn.Conv2d(s_ch, ch, 3, padding=1)
        self.low = nn.ModuleList([ModulatedBlock(ch, t_ch), ModulatedBlock(ch, t_ch)])
        self.up1 = nn.Conv2d(ch + mask_ch, ch // 2, 3, padding=1)
        self.mid = ModulatedBlock(ch // 2, t_ch)
        self.up2 = nn.Conv2d(ch // 2 + mask_ch, ch // 4, 3, padding=1)
        self.high = ModulatedBlock(ch // 4, t_ch)
        self.out = nn.Conv2d(ch // 4, 3, 3, padding=1)

    def forward(self, s: torch.Tensor, t: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        h = self.inp(s)
        for b in self.low:
            h = b(h, t)
        for up, block, scale in ((self.up1, self.mid, 2), (self.up2, self.high, 1)):
            h = F.interpolate(h, scale_factor=2, mode="nearest")
            m = F.interpolate(mask, size=h.shape[-2:], mode="nearest") if scale > 1 else mask
            h = block(F.leaky_relu(up(torch.cat([h, m], 1)), 0.2), t)
        return torch.tanh(self.out(h))


class CooccurrenceDiscriminator(nn.Module):
    """The swapping autoencoder's patch co-occurrence discriminator: does a patch share the texture of
    reference patches cut from the texture source image?  Logits (B,)."""

    def __init__(self, ch: int = 32, feat: int = 128) -> None:
        super().__init__()
        self.encode = nn.Sequential(
            nn.Conv2d(3, ch, 3, stride=2, padding=1),
            nn.LeakyReLU(0.2, True),
            nn.Conv2d(ch, 2 * ch, 3, stride=2, padding=1),
            nn.LeakyReLU(0.2, True),
            nn.Conv2d(2 * ch, feat, 3, stride=2, padding=1),
            nn.LeakyReLU(0.2, True),
            nn.AdaptiveAvgPool2d(1),
            nn.Flatten(),
        )
        self.classify = nn.Sequential(nn.Linear(2 * feat, feat), nn.LeakyReLU(0.2, True), nn.Linear(feat, 1))

    def forward(self, patch: torch.Tensor, refs: torch.Tensor) -> torch.Tensor:
        """``patch`` (B, 3, p, p); ``refs`` (B, K, 3, p, p) from the texture source."""
        b, k = refs.shape[:2]
        ref = self.encode(refs.flatten(0, 1)).view(b, k, -1).mean(1)
        return self.classify(torch.cat([self.encode(patch), ref], 1)).squeeze(1)


def random_patches(img: torch.Tensor, n: int, size: int, gen: torch.Generator | None = None) -> torch.Tensor:
    """``n`` random square crops of side ``size`` per image: (B, n, 3, size, size)."""
    b, _, h, w = img.shape
    ys = torch.randint(0, h - size + 1, (b, n), generator=gen)
    xs = torch.randint(0, w - size + 1, (b, n), generator=gen)
    return torch.stack(
        [
            torch.stack([img[i, :, y : y + size, x : x + size] for y, x in zip(ys[i], xs[i], strict=True)])
            for i in range(b)
        ]
    )
