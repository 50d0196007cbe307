"""pix2pixHD-style networks: a coarse-to-fine generator (global + local) and multi-scale discriminators.

Sized for CPU training at the dataset's training size (128x96): a few hundred thousand to a
few million parameters instead of pix2pixHD's 180 million at 2048x1024.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn
from torch.nn import functional as F

#: Normalisations a generator can use: pix2pixHD's instance norm, or batch norm / none, which keep
#: how much of each class an image holds (instance norm normalises that away per image).
NORMS = ("instance", "batch", "none")


def _norm(ch: int, kind: str = "instance") -> nn.Module:
    if kind == "instance":
        return nn.InstanceNorm2d(ch, affine=False)
    if kind == "batch":
        return nn.BatchNorm2d(ch)
    if kind == "none":
        return nn.Identity()
    raise ValueError(f"norm={kind!r}; allowed: {', '.join(NORMS)}")


class ResBlock(nn.Module):
    """Two 3x3 convolutions with instance norm and a skip connection (reflection padding)."""

    def __init__(self, ch: int, norm: str = "instance") -> None:
        super().__init__()
        self.body = nn.Sequential(
            nn.ReflectionPad2d(1),
            nn.Conv2d(ch, ch, 3),
            _norm(ch, norm),
            nn.ReLU(True),
            nn.ReflectionPad2d(1),
            nn.Conv2d(ch, ch, 3),
            _norm(ch, norm),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.body(x)


class GlobalContext(nn.Module):
    """Adds an MLP of the feature map's spatial mean to every cell (an image-wide summary)."""

    def __init__(self, ch: int) -> None:
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(ch, ch), nn.ReLU(True), nn.Linear(ch, ch))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.mlp(x.mean(dim=(2, 3)))[:, :, None, None]


class GlobalGenerator(nn.Module):
    """pix2pixHD's global generator G1: 7x7 stem, ``n_down`` stride-2 convolutions, residual blocks, back up.

    Args:
        in_ch / out_ch: input and output channels (e.g. one-hot classes in, class logits out).
        ngf: channels of the stem (doubling at each downsampling).
        n_down: downsamplings (input sides must divide by ``2 ** n_down``).
        n_blocks: residual blocks at the bottleneck.
        global_context: add the bottleneck's mean (through a small MLP) back to every bottleneck cell,
            so every output pixel sees the whole input (how many objects of each class there are).
        norm: one of :data:`NORMS`.
    """

    def __init__(
        self,
        in_ch: int,
        out_ch: int,
        ngf: int = 16,
        n_down: int = 3,
        n_blocks: int = 4,
        global_context: bool = False,
        norm: str = "instance",
    ) -> None:
        super().__init__()
        self.n_down = n_down
        layers: list[nn.Module] = [nn.ReflectionPad2d(3), nn.Conv2d(in_ch, ngf, 7), _norm(ngf, norm), nn.ReLU(True)]
        ch = ngf
        for _ in range(n_down):
            layers += [nn.Conv2d(ch, ch * 2, 3, stride=2, padding=1), _norm(ch * 2, norm), nn.ReLU(True)]
            ch *= 2
        if global_context:
            half = n_blocks // 2
            layers += [ResBlock(ch, norm) for _ in range(half)] + [GlobalContext(ch)]
            layers += [ResBlock(ch, norm) for _ in range(n_blocks - half)]
        else:
            layers += [ResBlock(ch, norm) for _ in range(n_blocks)]
        for _ in range(n_down):
            layers += [
                nn.ConvTranspose2d(ch, ch // 2, 3, stride=2, padding=1, output_padding=1),
                _norm(ch // 2, norm),
                nn.ReLU(True),
            ]
            ch //= 2
        self.features = nn.Sequential(*layers)
        self.head: nn.Module = nn.Sequential(nn.ReflectionPad2d(3), nn.Conv2d(ch, out_ch, 7))

    def forward(
        self, x: torch.Tensor, return_features: bool = False
    ) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
        f = self.features(x)
        out = self.head(f)
        return (out, f) if return_features else out


class LocalEnhancer(nn.Module):
    """pix2pixHD's coarse-to-fine generator: the global generator runs at half resolution and a local
    enhancer G2 adds its last features to the full-resolution front end.

    Args:
        in_ch / out_ch: input and output channels.
        ngf: channels of the local front end; the global generator uses twice as many.
        n_blocks_local: residual blocks of the local back end.
        global_kwargs: passed to :class:`GlobalGenerator` (``ngf`` is set to ``2 * ngf``).
    """

    def __init__(self, in_ch: int, out_ch: int, ngf: int = 8, n_blocks_local: int = 2, **global_kwargs: Any) -> None:
        super().__init__()
        self.global_net = GlobalGenerator(in_ch, out_ch, ngf=2 * ngf, **global_kwargs)
        self.global_net.head = nn.Identity()  # as in pix2pixHD: G1's last layer is dropped, its features feed G2
        self.front = nn.Sequential(
            nn.ReflectionPad2d(3),
            nn.Conv2d(in_ch, ngf, 7),
            _norm(ngf),
            nn.ReLU(True),
            nn.Conv2d(ngf, 2 * ngf, 3, stride=2, padding=1),
            _norm(2 * ngf),
            nn.ReLU(True),
        )
        self.back = nn.Sequential(
            *[ResBlock(2 * ngf) for _ in range(n_blocks_local)],
            nn.ConvTranspose2d(2 * ngf, ngf, 3, stride=2, padding=1, output_padding=1),
            _norm(ngf),
            nn.ReLU(True),
            nn.ReflectionPad2d(3),
            nn.Conv2d(ngf, out_ch, 7),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        half = F.avg_pool2d(x, 3, stride=2, padding=1, count_include_pad=False)
        _, g = self.global_net(half, return_features=True)
        return self.back(self.front(x) + g)


class PatchDiscriminator(nn.Module):
    """A PatchGAN discriminator that also returns its intermediate features (for feature matching)."""

    def __init__(self, in_ch: int, ndf: int = 16, n_layers: int = 3) -> None:
        super().__init__()
        blocks: list[nn.Module] = [
            nn.Sequential(nn.Conv2d(in_ch, ndf, 4, stride=2, padding=2), nn.LeakyReLU(0.2, True))
        ]
        ch = ndf
        for i in range(1, n_layers):
            nxt = min(ch * 2, 8 * ndf)
            stride = 2 if i < n_layers - 1 else 1
            blocks.append(
                nn.Sequential(nn.Conv2d(ch, nxt, 4, stride=stride, padding=2), _norm(nxt), nn.LeakyReLU(0.2, True))
            )
            ch = nxt
        blocks.append(nn.Conv2d(ch, 1, 4, stride=1, padding=2))
        self.blocks = nn.ModuleList(blocks)

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        feats = []
        for b in self.blocks:
            x = b(x)
            feats.append(x)
        return feats  # the last entry is the patch logits


class MultiscaleDiscriminator(nn.Module):
    """``n_scales`` patch discriminators on the image and its 2x, 4x, ... downsampled copies (pix2pixHD's D1-D3)."""

    def __init__(self, in_ch: int, ndf: int = 16, n_layers: int = 3, n_scales: int = 3) -> None:
        super().__init__()
        self.scales = nn.ModuleList(PatchDiscriminator(in_ch, ndf, n_layers) for _ in range(n_scales))

    def forward(self, x: torch.Tensor) -> list[list[torch.Tensor]]:
        out = []
        for i, d in enumerate(self.scales):
            if i:
                x = F.avg_pool2d(x, 3, stride=2, padding=1, count_include_pad=False)
            out.append(d(x))
        return out
