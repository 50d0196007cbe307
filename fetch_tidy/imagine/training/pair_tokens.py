"""The objects of a training pair as the placer learns them: class, rank within the class, tidy
place and what the messy scene shows of each."""

from __future__ import annotations

from typing import Any

import numpy as np

from fetch_tidy.imagine.networks.tokens import SCENE_FEATURES, instance_features
from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT


def pair_objects(
    instance: Any, messy_semantic: Any, classes: Any
) -> tuple[list[int], list[int], list[tuple[float, float]], Any]:
    """(class index, rank within class, tidy place, messy-scene features) of every object of a pair
    that its tidy image (``instance[1]``) shows, in slot order (the order the tidy rules line a
    class up in). The features (:func:`~fetch_tidy.imagine.networks.tokens.instance_features`)
    are read from the messy masks at the object's true messy centre, as a counter finds it at
    inference; an object the messy image does not show has zeros (its "present" feature 0)."""
    h, w = instance.shape[1:]
    cls: list[int] = []
    rank: list[int] = []
    xy: list[tuple[float, float]] = []
    messy: list[tuple[int, float, float] | None] = []
    seen: dict[int, int] = {}
    for j, c in enumerate(int(v) for v in classes):
        if c < 0:
            continue
        r = seen.get(c, 0)
        seen[c] = r + 1
        ys, xs = (instance[1] == SEG_FIRST_OBJECT + j).nonzero()
        if not len(xs):
            continue
        cls.append(c)
        rank.append(r)
        xy.append((2 * float(xs.mean()) / (w - 1) - 1, 2 * float(ys.mean()) / (h - 1) - 1))
        my, mx = (instance[0] == SEG_FIRST_OBJECT + j).nonzero()
        messy.append((SEG_FIRST_OBJECT + c, float(mx.mean()), float(my.mean())) if len(mx) else None)
    shown = [m for m in messy if m is not None]
    feats = instance_features(messy_semantic, shown)
    out = np.zeros((len(cls), SCENE_FEATURES), np.float32)
    rows = [t for t, m in enumerate(messy) if m is not None]
    out[rows] = feats
    return cls, rank, xy, out
