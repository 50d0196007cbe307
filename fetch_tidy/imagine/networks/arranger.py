"""The arranger: a messy semantic mask and a tidy style -> the tidy semantic mask (the placer's
places, a line packing where one was fitted, a pix2pixHD generator drawing the objects at them)."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.networks.packing import LinePacking
from fetch_tidy.imagine.networks.pix2pixhd import GlobalGenerator
from fetch_tidy.imagine.networks.placer import Placer
from fetch_tidy.imagine.networks.separation import split_at_places
from fetch_tidy.imagine.networks.tensors import class_ids, one_hot, style_planes
from fetch_tidy.imagine.networks.tokens import Found, coord_planes, placement_planes, scene_tokens
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES, SEG_FIRST_OBJECT
from fetch_tidy.scene.tidy import ARRANGEMENTS


class Arranger(nn.Module):
    """Messy mask (B, H, W) + tidy style (B,) + object counts -> tidy-mask logits: an object-level
    :class:`Placer` in front of a pix2pixHD-style global generator.

    The generator's input is the one-hot mask, the style as constant planes and the pixel
    coordinates. How many objects of each class there are decides the tidy layout everywhere, and
    a convolutional generator does not count reliably (it adds and drops objects, the thesis's
    failure). So, as pix2pixHD gives its generator instance information beside the semantic labels,
    the input's objects are counted (:func:`object_counts`, given with the mask), the placer
    puts each counted object somewhere in the tidy image, and the generator gets the places as one
    plane per class (:func:`placement_planes`) and draws the tidy mask around them. Batch norm by
    default rather than pix2pixHD's instance norm: instance norm removes, per image, how much of
    each class there is.

    With ``packing``, a :class:`~fetch_tidy.imagine.networks.packing.LinePacking` gives the places
    of the styles it was fitted to (line styles; they then extrapolate in count) and the placer
    those of the others.

    A blob the generator draws for several places of one class is split between them at
    inference (:mod:`~fetch_tidy.imagine.networks.separation`; :attr:`split_instances` False
    gives the generator's mask as drawn).
    """

    def __init__(
        self,
        ngf: int = 16,
        n_down: int = 3,
        n_blocks: int = 4,
        global_context: bool = True,
        norm: str = "batch",
        style_names: Sequence[str] = ARRANGEMENTS,
        reads_scene: bool = False,
        line_order: bool = False,
        packing: bool = False,
    ) -> None:
        super().__init__()
        c = NUM_SEG_CLASSES
        self.reads_scene = reads_scene
        #: The tidy styles of its style input, in the order of their indices.
        self.style_names = tuple(style_names)
        #: Channels of the generator's input (the condition its discriminators see, too).
        self.in_channels = c + len(self.style_names) + 2 + (c - SEG_FIRST_OBJECT)
        self.net = GlobalGenerator(
            self.in_channels, c, ngf=ngf, n_down=n_down, n_blocks=n_blocks, global_context=global_context, norm=norm
        )
        self.placer = Placer(n_styles=len(self.style_names), reads_scene=reads_scene, line_order=line_order)
        self.packing = LinePacking(len(self.style_names)) if packing else None
        #: Whether :meth:`tidy_mask` draws placed objects of one class apart (an inference step, no weights).
        self.split_instances = True

    def inputs(self, mask: torch.Tensor, style: torch.Tensor, places: torch.Tensor) -> torch.Tensor:
        """The generator's input tensor (also the condition its discriminators see); ``places`` is
        a :func:`placement_planes` map."""
        b, h, w = mask.shape
        planes = style_planes(style, h, w, len(self.style_names))
        parts = [one_hot(mask), planes, coord_planes(b, h, w, mask.device), places]
        return torch.cat(parts, 1)

    def places(self, *tokens: torch.Tensor, where: torch.Tensor | None = None) -> torch.Tensor:
        """(T, 2) places of object ``tokens`` (image index, class, rank, counts, style: what
        :meth:`Placer.forward` takes, with its ``where``): the line packing's for a style it is
        fitted to, the placer's for any other."""
        img, cls, rank, _, style = tokens
        xy = self.placer(*tokens, where)
        if self.packing is not None:
            packed, has = self.packing(img, cls, rank, style, where)
            xy = torch.where(has[:, None], packed, xy)
        assert isinstance(xy, torch.Tensor)
        return xy

    def placed(
        self, found: Found, mask: torch.Tensor, style: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(image index, class index, place (T, 2)) of each object ``found`` in ``mask`` (B, H, W)."""
        img, cls, rank, counts, where = scene_tokens(found, mask)
        return img, cls, self.places(img, cls, rank, counts, style, where=where)

    def draw(
        self, mask: torch.Tensor, style: torch.Tensor, found: Found | None
    ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
        """Tidy-mask logits of messy masks whose objects are ``found`` (a counter's centres), as the
        generator draws them, and where it placed each object (:meth:`placed`)."""
        if found is None or len(found) != len(mask):
            raise ConfigError("the arranger places the input's objects: give it each mask's found objects (centres)")
        img, cls, xy = self.placed(found, mask, style)
        out = self.net(self.inputs(mask, style, placement_planes(img, cls, xy, len(mask), *mask.shape[1:])))
        assert isinstance(out, torch.Tensor)
        return out, (img, cls, xy)

    def forward(self, mask: torch.Tensor, style: torch.Tensor, found: Found | None = None) -> torch.Tensor:
        """Tidy-mask logits of messy masks whose objects are ``found`` (a counter's centres)."""
        return self.draw(mask, style, found)[0]

    def tidy_mask(
        self,
        logits: torch.Tensor,
        placed: tuple[torch.Tensor, torch.Tensor, torch.Tensor],
        size: tuple[int, int] | None = None,
    ) -> torch.Tensor:
        """Class ids (B, H, W) of :meth:`draw`'s logits and places, resized (bilinear) to ``size``
        ((width, height); default theirs); with :attr:`split_instances`, a blob that holds several
        places of one class is split between them (:func:`~fetch_tidy.imagine.networks.separation.split_at_places`)."""
        mask = class_ids(logits, size)
        return split_at_places(mask, *placed) if self.split_instances else mask
