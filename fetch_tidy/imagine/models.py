"""The inference networks of goal imagination, each taking and giving what a user has: images in
[0, 1], class-id masks, tidy-style indices. Each is built from a few keyword settings (stored with
its weights) so that a weights file alone rebuilds it.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.pix2pixhd import GlobalGenerator
from fetch_tidy.imagine.swapping import StructureEncoder, SwapGenerator, TextureEncoder
from fetch_tidy.imagine.trainer import one_hot, style_planes, to_signed, to_unit
from fetch_tidy.imagine.unet import UNet
from fetch_tidy.scene.builder import NUM_SEG_CLASSES, SEG_FIRST_OBJECT
from fetch_tidy.scene.tidy import ARRANGEMENTS

N_STYLES = len(ARRANGEMENTS)


def coord_planes(b: int, h: int, w: int) -> torch.Tensor:
    """(B, 2, H, W) pixel coordinates in [-1, 1] (x, then y): tidy goals sit at fixed image places."""
    ys = torch.linspace(-1, 1, h)[:, None].expand(h, w)
    xs = torch.linspace(-1, 1, w)[None, :].expand(h, w)
    return torch.stack([xs, ys])[None].expand(b, -1, -1, -1)


class Segmenter(nn.Module):
    """RGB (B, 3, H, W) in [0, 1] -> class logits (B, C, H, W)."""

    def __init__(self, ngf: int = 16, depth: int = 4) -> None:
        super().__init__()
        self.net = UNet(3, NUM_SEG_CLASSES, ngf=ngf, depth=depth)

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        return self.net(to_signed(rgb))


class Arranger(nn.Module):
    """pix2pixHD-style global generator: messy mask (B, H, W) + tidy style (B,) -> tidy-mask logits.

    Its input is the one-hot mask, the style as constant planes, the pixel coordinates and (with
    ``class_histogram``) each object class's share of the image as constant planes: the count of
    each class, which the tidy layout depends on everywhere, is then in reach of every pixel. Batch
    norm by default rather than pix2pixHD's instance norm: instance norm removes, per image, how
    much of each class there is, which is what counting the objects needs.
    """

    def __init__(
        self,
        ngf: int = 16,
        n_down: int = 3,
        n_blocks: int = 4,
        global_context: bool = True,
        norm: str = "batch",
        class_histogram: bool = True,
    ) -> None:
        super().__init__()
        c = NUM_SEG_CLASSES
        self.class_histogram = class_histogram
        #: Channels of the generator's input (the condition its discriminators see, too).
        self.in_channels = c + N_STYLES + 2 + (c - SEG_FIRST_OBJECT if class_histogram else 0)
        self.net = GlobalGenerator(
            self.in_channels, c, ngf=ngf, n_down=n_down, n_blocks=n_blocks, global_context=global_context, norm=norm
        )

    def inputs(self, mask: torch.Tensor, style: torch.Tensor) -> torch.Tensor:
        """The generator's input tensor (also the condition its discriminators see)."""
        b, h, w = mask.shape
        x = one_hot(mask)
        parts = [x, style_planes(style, h, w), coord_planes(b, h, w).to(mask.device)]
        if self.class_histogram:
            # Each object class's share of the image (x100: about 0.3 per object at 128x96), as planes.
            share = x[:, SEG_FIRST_OBJECT:].mean(dim=(2, 3)) * 100
            parts.append(share[:, :, None, None].expand(-1, -1, h, w))
        return torch.cat(parts, 1)

    def forward(self, mask: torch.Tensor, style: torch.Tensor) -> torch.Tensor:
        out = self.net(self.inputs(mask, style))
        assert isinstance(out, torch.Tensor)
        return out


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


class Translator(nn.Module):
    """RGB -> RGB image translation with a tidy-style input (the pix2pix and CycleGAN baselines).

    Args:
        arch: ``unet`` (pix2pix) or ``resnet`` (CycleGAN's residual generator).
        styled: take the tidy style as constant input planes (messy -> tidy); ``False`` for
            CycleGAN's tidy -> messy generator.
    """

    def __init__(self, arch: str = "unet", ngf: int = 16, styled: bool = True) -> None:
        super().__init__()
        self.styled = styled
        in_ch = 3 + (N_STYLES if styled else 0)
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
            x = torch.cat([x, style_planes(style, *x.shape[-2:])], 1)
        out = self.net(x)
        assert isinstance(out, torch.Tensor)
        return to_unit(torch.tanh(out))


class KeypointNet(nn.Module):
    """RGB (B, 3, H, W) in [0, 1] -> DOPE-style maps (B, 25, H, W): nine belief maps (cuboid corners,
    centroid) and an (x, y) corner-to-centroid field per corner (see :mod:`fetch_tidy.perception.keypoints`)."""

    def __init__(self, ngf: int = 16, depth: int = 4) -> None:
        super().__init__()
        self.net = UNet(3, 25, ngf=ngf, depth=depth)

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        out = self.net(to_signed(rgb))
        assert isinstance(out, torch.Tensor)
        return out


#: Inference network class of each kind of weights file.
MODEL_CLASSES: dict[str, type[nn.Module]] = {
    "segmenter": Segmenter,
    "arranger": Arranger,
    "texture": TextureRestorer,
    "translator": Translator,
    "keypoints": KeypointNet,
}


def build_model(kind: str, kwargs: dict[str, Any]) -> nn.Module:
    """Build an inference network of ``kind`` from its settings."""
    if kind not in MODEL_CLASSES:
        raise ConfigError(f"model kind {kind!r}; allowed: {', '.join(MODEL_CLASSES)}")
    return MODEL_CLASSES[kind](**kwargs)
