"""Counting objects in a semantic mask: the one rule the imaginers, the evaluation and the pose estimator share.

An object blob is a connected component (8-connected) of one object class of at least
:data:`MIN_AREA` pixels. Neighbours of one class often touch in the image (a tall box hides the
gap to the next), so a blob of ``area`` pixels counts as ``max(1, round(area / typical))``
objects (:func:`objects_in`), ``typical`` being the area one object of its class covers. Where the
typical area comes from is the caller's: a table measured on a dataset
(:func:`fetch_tidy.imagine.evaluation.metrics.object_areas`; a class missing from it counts one object per
blob), or the camera's projection of the object model (the geometric estimator).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT

#: Smallest component (pixels) that counts as an object: smaller specks are generator noise.
MIN_AREA = 6


@dataclass(frozen=True)
class Component:
    """One object blob of a semantic mask.

    Attributes:
        cls: its class id (``SEG_FIRST_OBJECT`` + index into ``OBJECT_NAMES``).
        centroid: (x, y) pixels.
        area: pixels.
        pixels: (H, W) bool, the blob.
    """

    cls: int
    centroid: npt.NDArray[np.float64]
    area: int
    pixels: npt.NDArray[np.bool_]


def components(mask: npt.NDArray[np.integer], min_area: int = MIN_AREA) -> list[Component]:
    """Every object blob of a semantic mask (H, W), by class id, then by label."""
    mask = np.asarray(mask)
    out = []
    for cls in np.unique(mask):
        if cls < SEG_FIRST_OBJECT or cls >= SEG_FIRST_OBJECT + len(OBJECT_NAMES):
            continue
        n, labels, stats, cents = cv2.connectedComponentsWithStats((mask == cls).astype(np.uint8), connectivity=8)
        out += [
            Component(int(cls), cents[i], int(stats[i, cv2.CC_STAT_AREA]), labels == i)
            for i in range(1, n)
            if stats[i, cv2.CC_STAT_AREA] >= min_area
        ]
    return out


def objects_in(area: float, typical: float) -> int:
    """How many objects a blob of ``area`` pixels holds, one of them covering ``typical`` pixels."""
    return max(1, round(area / typical))


def count_objects(
    mask: npt.NDArray[np.integer], areas: Mapping[int, float] | None = None, min_area: int = MIN_AREA
) -> Counter[int]:
    """Objects per class id in a semantic mask; ``areas`` (class id -> typical object area, px)
    splits merged neighbours (classes missing from it count one object per blob)."""
    out: Counter[int] = Counter()
    for c in components(mask, min_area):
        typical = (areas or {}).get(c.cls)
        out[c.cls] += objects_in(c.area, typical) if typical else 1
    return out


def split_blob(comp: npt.NDArray[np.bool_], k: int) -> list[npt.NDArray[np.bool_]]:
    """A blob's pixels in ``k`` clusters (k-means on pixel positions, seeded: always the same split)."""
    ys, xs = np.nonzero(comp)
    if k == 1 or len(xs) < 2 * k:
        return [comp]
    pts = np.column_stack([xs, ys]).astype(np.float32)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 0.1)
    cv2.setRNGSeed(0)  # the same mask always splits the same way
    _, lab, _ = cv2.kmeans(pts, k, None, crit, 5, cv2.KMEANS_PP_CENTERS)
    parts = []
    for j in range(k):
        m = np.zeros_like(comp)
        sel = lab.ravel() == j
        m[ys[sel], xs[sel]] = True
        parts.append(m)
    return parts
