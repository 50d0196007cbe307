"""The placer: where each object of a scene goes, as image coordinates, from its tokens (the
arranger's learned places)."""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.networks.tokens import (
    KEY_SCALE,
    MAX_COUNT,
    N_STYLES,
    ORDER_FEATURES,
    SCENE_FEATURES,
)
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES, OBJECT_NAMES, SEG_FIRST_OBJECT
from fetch_tidy.scene.tidy import oriented_extents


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
