"""The inference networks of goal imagination, each taking and giving what a user has: images in
[0, 1], class-id masks, tidy-style indices. Each is built from a few keyword settings (stored with
its weights) so that a weights file alone rebuilds it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from fetch_tidy import checks
from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.networks.packing import LinePacking
from fetch_tidy.imagine.networks.pix2pixhd import GlobalGenerator
from fetch_tidy.imagine.networks.separation import split_at_places
from fetch_tidy.imagine.networks.swapping import StructureEncoder, SwapGenerator, TextureEncoder
from fetch_tidy.imagine.networks.tensors import class_ids, one_hot, style_planes, to_signed, to_unit
from fetch_tidy.imagine.networks.unet import UNet
from fetch_tidy.plugins import Registry
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES, OBJECT_NAMES, SEG_FIRST_OBJECT
from fetch_tidy.scene.tidy import ARRANGEMENTS, oriented_extents

#: Style inputs of a network trained on every style the env knows (training builds its networks so).
N_STYLES = len(ARRANGEMENTS)


def coord_planes(b: int, h: int, w: int, device: torch.device | None = None) -> torch.Tensor:
    """(B, 2, H, W) pixel coordinates in [-1, 1] (x, then y): tidy goals sit at fixed image places."""
    ys = torch.linspace(-1, 1, h, device=device)[:, None].expand(h, w)
    xs = torch.linspace(-1, 1, w, device=device)[None, :].expand(h, w)
    return torch.stack([xs, ys])[None].expand(b, -1, -1, -1)


#: Most objects of one class the count code tells apart (more count as this many).
MAX_COUNT = 8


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


#: Features of an object token that say where it stands in the messy image and how big it looks:
#: centre x, y (the image coordinates of :func:`coord_planes`), area (share of the image, x100),
#: width and height (shares of the image's), and 1 (0 for an object the messy image does not show).
SCENE_FEATURES = 6


#: Features of an object token under its style's line order (:meth:`Placer.line_order`): how many
#: of its scene's objects come before it (/ :data:`MAX_COUNT`), their total length along a line, the
#: scene's total length and its own (decimetres, from the object catalogue).
ORDER_FEATURES = 4
#: Scale of the line order's keys (a key moves this much faster than its weight under Adam's steps).
KEY_SCALE = 10.0


def instance_features(mask: Any, centres: Sequence[tuple[int, float, float]]) -> Any:
    """(T, :data:`SCENE_FEATURES`) features of the objects found in a semantic mask (H, W) at
    ``centres`` ((class id, x, y) pixels, as a counter finds them): each class's pixels go to the
    nearest centre of that class, and each object's share gives its centre (the centroid of its
    pixels: a heatmap's peak is a whole pixel), area and extent."""
    h, w = mask.shape
    out = np.zeros((len(centres), SCENE_FEATURES), np.float32)
    by_class: dict[int, list[int]] = {}
    for t, (c, _, _) in enumerate(centres):
        by_class.setdefault(c, []).append(t)
    for c, ts in by_class.items():
        ys, xs = (mask == c).nonzero()
        pts = np.array([(centres[t][1], centres[t][2]) for t in ts])
        dist = (xs[:, None] - pts[None, :, 0]) ** 2 + (ys[:, None] - pts[None, :, 1]) ** 2
        owner = np.argmin(dist, 1) if len(xs) else np.zeros(0, np.int64)
        for k, t in enumerate(ts):
            mine = owner == k
            x, y = (xs[mine].mean(), ys[mine].mean()) if mine.any() else pts[k]  # finer than a peak's pixel
            out[t, :2] = (2 * x / (w - 1) - 1, 2 * y / (h - 1) - 1)
            if mine.any():
                out[t, 2] = 100 * mine.sum() / (h * w)
                out[t, 3] = (xs[mine].max() - xs[mine].min() + 1) / w
                out[t, 4] = (ys[mine].max() - ys[mine].min() + 1) / h
            out[t, 5] = 1.0
    return out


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


def _slots(img: torch.Tensor, b: int) -> torch.Tensor:
    """Each token's slot in its scene's sequence, of tokens of ``b`` scenes in any order."""
    of_img = F.one_hot(img, b)
    return (of_img.cumsum(0) * of_img).sum(1) - 1


class Placer(nn.Module):
    """Object-level arrangement: where each object goes in the tidy image.

    One token per object: its class, its rank within its class, and the scene (its object counts
    and the tidy style); with ``reads_scene``, also where the object stands and how big it looks
    (:func:`instance_features`), so that a style whose layout depends on where objects are (e.g.
    ``in_place``) can be learned. Where an object goes in a tidy layout depends on which other
    objects come before it in its line and how wide they are, so the tokens of one scene attend to
    each other (a transformer encoder over the scene's objects, as a set model) before a head
    gives each object's place (x, y) in the image coordinates of :func:`coord_planes`. Every
    object the input holds gets exactly one place.

    With ``line_order``, each style also learns an order key per class, and each token is told
    (:meth:`order_features`) how many of its scene's objects come before it in that order and how
    long they are along a line: the sort in front of a line layout, as a learned step. A
    style that lines objects up in another order (``size``) then learns one key per class rather
    than every layout, and a token's place follows from lengths that add up the same way for
    more objects than training showed.
    """

    def __init__(
        self,
        width: int = 128,
        layers: int = 3,
        heads: int = 4,
        n_styles: int = N_STYLES,
        reads_scene: bool = False,
        line_order: bool = False,
    ) -> None:
        super().__init__()
        n_obj = NUM_SEG_CLASSES - SEG_FIRST_OBJECT
        self.n_styles = n_styles
        self.reads_scene = reads_scene
        self.line_order = line_order
        if line_order:  # keys start equal (no order yet); the features' weights at zero
            self.key = nn.Embedding(n_styles * n_obj, 1)
            nn.init.zeros_(self.key.weight)
            self.ordered = nn.Linear(ORDER_FEATURES, width)
            nn.init.zeros_(self.ordered.weight)
            nn.init.zeros_(self.ordered.bias)
            lengths = [10 * oriented_extents(name)[2] for name in OBJECT_NAMES[:n_obj]]
            self.register_buffer("length", torch.tensor(lengths, dtype=torch.float32))
        if reads_scene:  # starts at zero: a placer that did not read the scene keeps its places
            self.where = nn.Linear(SCENE_FEATURES, width)
            nn.init.zeros_(self.where.weight)
            nn.init.zeros_(self.where.bias)
        self.cls = nn.Embedding(n_obj, width)
        self.rank = nn.Embedding(MAX_COUNT, width)
        self.scene = nn.Linear(n_obj * (MAX_COUNT + 2) + n_styles, width)
        layer = nn.TransformerEncoderLayer(width, heads, 2 * width, dropout=0.0, batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.head = nn.Sequential(nn.Linear(width, width), nn.ReLU(True), nn.Linear(width, 2))

    def forward(
        self,
        img: torch.Tensor,
        cls: torch.Tensor,
        rank: torch.Tensor,
        counts: torch.Tensor,
        style: torch.Tensor,
        where: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """(T, 2) places of the tokens (:func:`object_tokens`) of scenes with ``counts`` and ``style``;
        ``where`` (T, :data:`SCENE_FEATURES`): the tokens' :func:`instance_features` (read only by a
        placer that reads the scene)."""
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
        slot = _slots(img, b)
        seq = torch.zeros(b, int(slot.max()) + 1, self.cls.embedding_dim, device=counts.device)
        pad = torch.ones(seq.shape[:2], dtype=torch.bool, device=counts.device)
        token = self.cls(cls) + self.rank(rank.clamp(0, MAX_COUNT - 1)) + self.scene(scene)[img]
        if self.reads_scene:
            if where is None:
                raise ConfigError("this placer reads the scene: give it the objects' instance_features")
            token = token + self.where(where)
        if self.line_order:
            token = token + self.ordered(self.order_features(img, cls, rank, style))
        seq = seq.index_put((img, slot), token)
        pad[img, slot] = False
        out = self.head(self.encoder(seq, src_key_padding_mask=pad)[img, slot])
        assert isinstance(out, torch.Tensor)
        return out

    def order_features(
        self, img: torch.Tensor, cls: torch.Tensor, rank: torch.Tensor, style: torch.Tensor
    ) -> torch.Tensor:
        """(T, :data:`ORDER_FEATURES`) features of tokens under their scene's style's line order.

        Object ``j`` comes before object ``i`` of its scene when the style's key of its class is
        lower (half when they are equal); one class's objects come in rank order. The order is
        hard, and its gradient that of ``sigmoid(key_i - key_j)`` (a straight-through estimate),
        so the keys learn while the features stay exact counts and lengths."""
        b = int(img.max()) + 1 if len(img) else 0
        slot = _slots(img, b)
        n = int(slot.max()) + 1 if len(img) else 0

        def padded(v: torch.Tensor, fill: float) -> torch.Tensor:  # (B, N): each scene's tokens by slot
            return torch.full((b, n), fill, dtype=v.dtype, device=v.device).index_put((img, slot), v)

        lengths = self.length
        assert isinstance(lengths, torch.Tensor)
        key = padded(KEY_SCALE * self.key(style[img] * self.cls.num_embeddings + cls)[:, 0], 0.0)
        klass, order, length = padded(cls, -1), padded(rank, 0), padded(lengths[cls], 0.0)
        diff = key[:, :, None] - key[:, None, :]  # (B, N, N): token i of a scene against its token j
        soft = torch.sigmoid(diff)
        before = (diff > 0).float() + 0.5 * (diff == 0).float() + soft - soft.detach()
        in_rank = (order[:, None, :] < order[:, :, None]).float()
        before = torch.where(klass[:, :, None] == klass[:, None, :], in_rank, before)
        before = before * (klass >= 0).float()[:, None, :]  # padding comes before nothing
        total = length.sum(1, keepdim=True).expand(-1, n)
        feats = torch.stack([before.sum(2) / MAX_COUNT, (before * length[:, None, :]).sum(2), total, length], 2)
        return feats[img, slot]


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


#: The objects found in each image of a batch: (class id, x, y) pixels each (a counter's ``centres``).
Found = Sequence[Sequence[tuple[int, float, float]]]


def scene_tokens(
    found: Found, mask: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """(image index, class index, rank within class, per-scene counts (B, n classes), scene
    features (T, :data:`SCENE_FEATURES`)) of the objects found in masks (B, H, W): at most
    :data:`MAX_COUNT` of a class a scene, ranked in the order found."""
    n_obj = NUM_SEG_CLASSES - SEG_FIRST_OBJECT
    counts = torch.zeros(len(found), n_obj, dtype=torch.long)
    img: list[int] = []
    cls: list[int] = []
    rank: list[int] = []
    feats = []
    masks = mask.cpu().numpy()
    for i, objs in enumerate(found):
        kept = []
        for c, x, y in objs:
            k = c - SEG_FIRST_OBJECT
            if 0 <= k < n_obj and counts[i, k] < MAX_COUNT:
                img.append(i)
                cls.append(k)
                rank.append(int(counts[i, k]))
                counts[i, k] += 1
                kept.append((c, x, y))
        feats.append(instance_features(masks[i], kept))
    dev = mask.device
    where = torch.from_numpy(np.concatenate(feats) if feats else np.zeros((0, SCENE_FEATURES), np.float32))
    return (
        torch.tensor(img, dtype=torch.long, device=dev),
        torch.tensor(cls, dtype=torch.long, device=dev),
        torch.tensor(rank, dtype=torch.long, device=dev),
        counts.to(dev),
        where.to(dev),
    )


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
    centroid) and an (x, y) corner-to-centroid field per corner
    (see :mod:`fetch_tidy.perception.keypoint_estimator`)."""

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
    ("instances", InstanceNet),
):
    NETWORKS.register(_kind, _cls)


def build_model(kind: str, kwargs: dict[str, Any]) -> nn.Module:
    """Build an inference network of ``kind`` from its settings."""
    checks.choice("model kind", kind, NETWORKS.names())
    return NETWORKS.get(kind)(**kwargs)
