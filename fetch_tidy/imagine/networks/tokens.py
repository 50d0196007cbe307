"""What the arranger's networks read besides masks: image coordinates, the per-class count code of
object tokens, the messy scene's per-object features and the placement planes drawn from places."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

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
