"""The translator of the image-to-image baselines: messy RGB (and a style) -> tidy RGB."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.networks.pix2pixhd import GlobalGenerator
from fetch_tidy.imagine.networks.tensors import style_planes, to_signed, to_unit
from fetch_tidy.imagine.networks.unet import UNet
from fetch_tidy.scene.tidy import ARRANGEMENTS


class Translator(nn.Module):
    """RGB -> RGB image translation with a tidy-style input (the pix2pix and CycleGAN baselines).

    Args:
        arch: ``unet`` (pix2pix) or ``resnet`` (CycleGAN's residual generator).
        styled: take the tidy style as constant input planes (messy -> tidy); ``False`` for
            CycleGAN's tidy -> messy generator.
    """

    def __init__(
        self, arch: str = "unet", ngf: int = 16, styled: bool = True, style_names: Sequence[str] = ARRANGEMENTS
    ) -> None:
        super().__init__()
        self.styled = styled
        #: The tidy styles of its style input, in the order of their indices (none when not styled).
        self.style_names = tuple(style_names) if styled else ()
        in_ch = 3 + len(self.style_names)
        if arch == "unet":
            self.net: nn.Module = UNet(in_ch, 3, ngf=ngf, depth=4)
        elif arch == "resnet":
            self.net = GlobalGenerator(in_ch, 3, ngf=ngf, n_down=2, n_blocks=4)
        else:
            raise ConfigError(f"arch={arch!r}; allowed: unet, resnet")

    def forward(self, rgb: torch.Tensor, style: torch.Tensor | None = None) -> torch.Tensor:
        x = to_signed(rgb)
        if self.styled:
            if style is None:
                raise ConfigError("this translator needs a tidy style")
            h, w = x.shape[-2:]
            x = torch.cat([x, style_planes(style, h, w, len(self.style_names))], 1)
        out = self.net(x)
        assert isinstance(out, torch.Tensor)
        return to_unit(torch.tanh(out))
