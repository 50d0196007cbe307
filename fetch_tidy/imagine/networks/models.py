"""The inference networks of goal imagination, each taking and giving what a user has: images in
[0, 1], class-id masks, tidy-style indices. Each is built from a few keyword settings (stored with
its weights) so that a weights file alone rebuilds it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import torch
from torch import nn
from torch.nn import functional as F

from fetch_tidy import checks
from fetch_tidy.counting import count_objects
from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.networks.pix2pixhd import GlobalGenerator
from fetch_tidy.imagine.networks.swapping import StructureEncoder, SwapGenerator, TextureEncoder
from fetch_tidy.imagine.networks.tensors import one_hot, style_planes, to_signed, to_unit
from fetch_tidy.imagine.networks.unet import UNet
from fetch_tidy.registry import Registry
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES, SEG_FIRST_OBJECT
from fetch_tidy.scene.tidy import ARRANGEMENTS

#: Style inputs of a network trained on every style the env knows (training builds its networks so).
N_STYLES = len(ARRANGEMENTS)


def coord_planes(b: int, h: int, w: int, device: torch.device | None = None) -> torch.Tensor:
    """(B, 2, H, W) pixel coordinates in [-1, 1] (x, then y): tidy goals sit at fixed image places."""
    ys = torch.linspace(-1, 1, h, device=device)[:, None].expand(h, w)
    xs = torch.linspace(-1, 1, w, device=device)[None, :].expand(h, w)
    return torch.stack([xs, ys])[None].expand(b, -1, -1, -1)


#: Most objects of one class the count code tells apart (more count as this many).
MAX_COUNT = 8


def object_counts(masks: torch.Tensor, areas: Mapping[int, float]) -> torch.Tensor:
    """(B, n object classes) objects per class in semantic masks (B, H, W), counted as the rule-based
    imaginer and the evaluation count them (:func:`~fetch_tidy.counting.count_objects`:
    connected components, merged neighbours split by ``areas``), at most :data:`MAX_COUNT`."""
    out = torch.zeros(len(masks), NUM_SEG_CLASSES - SEG_FIRST_OBJECT, dtype=torch.long)
    for i, m in enumerate(masks.cpu().numpy()):
        for cls, n in count_objects(m, areas).items():
            out[i, cls - SEG_FIRST_OBJECT] = min(n, MAX_COUNT)
    return out.to(masks.device)


def object_tokens(counts: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """One token per counted object of (B, n classes) counts: (image index, class index, rank within
    its class), each (T,), class by class in catalogue order."""
    img, cls, rank = [], [], []
    for i, row in enumerate(counts.tolist()):
        for c, n in enumerate(row):
            img += [i] * n
            cls += [c] * n
            rank += list(range(n))
    dev = counts.device
    return (
        torch.tensor(img, dtype=torch.long, device=dev),
        torch.tensor(cls, dtype=torch.long, device=dev),
        torch.tensor(rank, dtype=torch.long, device=dev),
    )


def mask_places(instance: Any, classes: Any) -> tuple[list[int], list[int], list[tuple[float, float]]]:
    """(class index, rank within class, place) of every object visible in an instance mask (H, W):
    its pixels' centroid in the image coordinates of :func:`coord_planes`. ``classes[j]`` is the
    class index of slot ``j`` (instance id ``SEG_FIRST_OBJECT + j``; -1 for an empty slot); a
    class's objects are ranked in slot order, the order the tidy rule lines them up in."""
    h, w = instance.shape
    cls_out: list[int] = []
    rank_out: list[int] = []
    xy: list[tuple[float, float]] = []
    seen: dict[int, int] = {}
    for j, c in enumerate(int(v) for v in classes):
        if c < 0:
            continue
        ys, xs = (instance == SEG_FIRST_OBJECT + j).nonzero()
        rank = seen.get(c, 0)
        seen[c] = rank + 1
        if len(xs):
            cls_out.append(c)
            rank_out.append(rank)
            xy.append((2 * float(xs.mean()) / (w - 1) - 1, 2 * float(ys.mean()) / (h - 1) - 1))
    return cls_out, rank_out, xy


def placement_planes(
    img: torch.Tensor, cls: torch.Tensor, xy: torch.Tensor, b: int, h: int, w: int, sigma: float = 1.5
) -> torch.Tensor:
    """(B, n classes, H, W) placement map: a Gaussian peak (``sigma`` px) at each object's place
    ``xy`` (T, 2), in the image coordinates of :func:`coord_planes`, on its class's plane."""
    n_obj = NUM_SEG_CLASSES - SEG_FIRST_OBJECT
    out = torch.zeros(b, n_obj, h, w, device=xy.device)
    if len(xy) == 0:
        return out
    px = (xy[:, 0] + 1) * (w - 1) / 2
    py = (xy[:, 1] + 1) * (h - 1) / 2
    xs = torch.arange(w, device=xy.device, dtype=xy.dtype)
    ys = torch.arange(h, device=xy.device, dtype=xy.dtype)
    peak = torch.exp(
        -((ys[None, :, None] - py[:, None, None]) ** 2 + (xs[None, None, :] - px[:, None, None]) ** 2) / (2 * sigma**2)
    )
    flat = out.view(b * n_obj, h, w)
    idx = (img * n_obj + cls)[:, None, None].expand(-1, h, w)
    flat.scatter_reduce_(0, idx, peak, reduce="amax")
    return out


class Placer(nn.Module):
    """Object-level arrangement: where each object goes in the tidy image.

    One token per object: its class, its rank within its class, and the scene (its object counts
    and the tidy style). Where an object goes in a tidy layout depends on which other objects
    come before it in its line and how wide they are, so the tokens of one scene attend to each
    other (a transformer encoder over the scene's objects, as a set model) before a head gives
    each object's place (x, y) in the image coordinates of :func:`coord_planes`. Every object the
    input holds gets exactly one place.
    """

    def __init__(self, width: int = 128, layers: int = 3, heads: int = 4, n_styles: int = N_STYLES) -> None:
        super().__init__()
        n_obj = NUM_SEG_CLASSES - SEG_FIRST_OBJECT
        self.n_styles = n_styles
        self.cls = nn.Embedding(n_obj, width)
        self.rank = nn.Embedding(MAX_COUNT, width)
        self.scene = nn.Linear(n_obj * (MAX_COUNT + 2) + n_styles, width)
        layer = nn.TransformerEncoderLayer(width, heads, 2 * width, dropout=0.0, batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.head = nn.Sequential(nn.Linear(width, width), nn.ReLU(True), nn.Linear(width, 2))

    def forward(
        self, img: torch.Tensor, cls: torch.Tensor, rank: torch.Tensor, counts: torch.Tensor, style: torch.Tensor
    ) -> torch.Tensor:
        """(T, 2) places of the tokens (:func:`object_tokens`) of scenes with ``counts`` and ``style``."""
        b = counts.shape[0]
        if len(img) == 0:
            return torch.zeros(0, 2, device=counts.device)
        scene = torch.cat(
            [
                F.one_hot(counts.clamp(0, MAX_COUNT), MAX_COUNT + 1).flatten(1).float(),
                counts.float() / MAX_COUNT,
                F.one_hot(style, self.n_styles).float(),
            ],
            1,
        )
        # Each token's slot in its scene's sequence (tokens may come in any order).
        of_img = F.one_hot(img, b)
        slot = (of_img.cumsum(0) * of_img).sum(1) - 1
        seq = torch.zeros(b, int(slot.max()) + 1, self.cls.embedding_dim, device=counts.device)
        pad = torch.ones(seq.shape[:2], dtype=torch.bool, device=counts.device)
        token = self.cls(cls) + self.rank(rank.clamp(0, MAX_COUNT - 1)) + self.scene(scene)[img]
        seq = seq.index_put((img, slot), token)
        pad[img, slot] = False
        out = self.head(self.encoder(seq, src_key_padding_mask=pad)[img, slot])
        assert isinstance(out, torch.Tensor)
        return out


class Segmenter(nn.Module):
    """RGB (B, 3, H, W) in [0, 1] -> class logits (B, C, H, W)."""

    def __init__(self, ngf: int = 16, depth: int = 4) -> None:
        super().__init__()
        self.net = UNet(3, NUM_SEG_CLASSES, ngf=ngf, depth=depth)

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        return self.net(to_signed(rgb))


class Arranger(nn.Module):
    """Messy mask (B, H, W) + tidy style (B,) + object counts -> tidy-mask logits: an object-level
    :class:`Placer` in front of a pix2pixHD-style global generator.

    The generator's input is the one-hot mask, the style as constant planes and the pixel
    coordinates. How many objects of each class there are decides the tidy layout everywhere, and
    a convolutional generator does not count reliably (it adds and drops objects, the thesis's
    failure). So, as pix2pixHD gives its generator instance information beside the semantic labels,
    the arranger counts the input's objects (:func:`object_counts`, given with the mask), the placer
    puts each counted object somewhere in the tidy image, and the generator gets the places as one
    plane per class (:func:`placement_planes`) and draws the tidy mask around them. Batch norm by
    default rather than pix2pixHD's instance norm: instance norm removes, per image, how much of
    each class there is.
    """

    def __init__(
        self,
        ngf: int = 16,
        n_down: int = 3,
        n_blocks: int = 4,
        global_context: bool = True,
        norm: str = "batch",
        style_names: Sequence[str] = ARRANGEMENTS,
    ) -> None:
        super().__init__()
        c = NUM_SEG_CLASSES
        #: The tidy styles of its style input, in the order of their indices.
        self.style_names = tuple(style_names)
        #: Channels of the generator's input (the condition its discriminators see, too).
        self.in_channels = c + len(self.style_names) + 2 + (c - SEG_FIRST_OBJECT)
        self.net = GlobalGenerator(
            self.in_channels, c, ngf=ngf, n_down=n_down, n_blocks=n_blocks, global_context=global_context, norm=norm
        )
        self.placer = Placer(n_styles=len(self.style_names))

    def inputs(self, mask: torch.Tensor, style: torch.Tensor, places: torch.Tensor) -> torch.Tensor:
        """The generator's input tensor (also the condition its discriminators see); ``places`` is
        a :func:`placement_planes` map."""
        b, h, w = mask.shape
        planes = style_planes(style, h, w, len(self.style_names))
        parts = [one_hot(mask), planes, coord_planes(b, h, w, mask.device), places]
        return torch.cat(parts, 1)

    def place(self, counts: torch.Tensor, style: torch.Tensor, h: int, w: int) -> torch.Tensor:
        """The placement map of scenes with ``counts`` (B, n classes) objects, as the placer puts them."""
        img, cls, rank = object_tokens(counts)
        xy = self.placer(img, cls, rank, counts, style)
        return placement_planes(img, cls, xy, len(counts), h, w)

    def forward(self, mask: torch.Tensor, style: torch.Tensor, counts: torch.Tensor | None = None) -> torch.Tensor:
        if counts is None:
            raise ConfigError("the arranger places the input's objects: give it their counts (object_counts)")
        out = self.net(self.inputs(mask, style, self.place(counts, style, *mask.shape[1:])))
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


#: Inference network class of each kind of weights file: the built-ins, then plugins (entry-point
#: group ``fetch_tidy.networks``; a weights file names its kind, so a new network never touches this file).
NETWORKS: Registry[type[nn.Module]] = Registry("network", group="fetch_tidy.networks")
for _kind, _cls in (
    ("segmenter", Segmenter),
    ("arranger", Arranger),
    ("texture", TextureRestorer),
    ("translator", Translator),
    ("keypoints", KeypointNet),
):
    NETWORKS.register(_kind, _cls)


def build_model(kind: str, kwargs: dict[str, Any]) -> nn.Module:
    """Build an inference network of ``kind`` from its settings."""
    checks.choice("model kind", kind, NETWORKS.names())
    return NETWORKS.get(kind)(**kwargs)
