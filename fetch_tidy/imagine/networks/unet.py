"""pix2pix's U-Net generator (encoder-decoder with skip connections), sized for 128x96 on CPU.

Used by the pix2pix baseline (RGB -> RGB) and by the segmentation stage (RGB -> class logits),
where the skips keep the one-pixel boundaries of small objects that a bottleneck would blur.
"""

from __future__ import annotations

import torch
from torch import nn

from fetch_tidy.errors import ConfigError


class UNet(nn.Module):
    """U-Net with ``depth`` stride-2 levels; input sides must divide by ``2 ** depth``.

    Args:
        in_ch / out_ch: input and output channels.
        ngf: channels of the first level (doubling per level, at most ``8 * ngf``).
        depth: levels.
    """

    def __init__(self, in_ch: int, out_ch: int, ngf: int = 16, depth: int = 4) -> None:
        super().__init__()
        self.depth = depth
        chs = [min(ngf * 2**i, 8 * ngf) for i in range(depth + 1)]
        self.stem = nn.Sequential(nn.Conv2d(in_ch, chs[0], 3, padding=1), nn.LeakyReLU(0.2, True))
        self.down = nn.ModuleList(
            nn.Sequential(
                nn.Conv2d(chs[i], chs[i + 1], 4, stride=2, padding=1),
                nn.InstanceNorm2d(chs[i + 1]),
                nn.LeakyReLU(0.2, True),
                nn.Conv2d(chs[i + 1], chs[i + 1], 3, padding=1),
                nn.InstanceNorm2d(chs[i + 1]),
                nn.LeakyReLU(0.2, True),
            )
            for i in range(depth)
        )
        self.up = nn.ModuleList(
            nn.Sequential(
                nn.ConvTranspose2d(chs[i + 1] * (1 if i == depth - 1 else 2), chs[i], 4, stride=2, padding=1),
                nn.InstanceNorm2d(chs[i]),
                nn.ReLU(True),
            )
            for i in range(depth)
        )
        self.head = nn.Conv2d(2 * chs[0], out_ch, 3, padding=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        height, width = x.shape[-2:]
        step = 2**self.depth
        if height % step or width % step:
            raise ConfigError(
                f"images of {width}x{height}: this U-Net halves them {self.depth} times, so their sides must divide by "
                f"{step} (e.g. 128x96, 48x32); make the data at such a size (fetch-tidy data generate --size)"
            )
        skips = [self.stem(x)]
        for d in self.down:
            skips.append(d(skips[-1]))
        h = skips.pop()
        for i in reversed(range(self.depth)):
            h = self.up[i](h)
            h = torch.cat([h, skips.pop()], 1)
        return self.head(h)
