"""Objects lying down, read from the heights of the top-down map.

Every pose the geometric estimator fits is of an object standing upright. A box a slip tipped
onto a face or a side shows a footprint two or three standing ones could fill, and a standing
silhouette fits it well enough to be grasped at, with the fingers closing on air above it. Its
top gives it away: 6 or 16 cm high where a standing cracker box is 21. A region of a class's
cells whose top is well below that class's standing height and near one of the heights it lies
at is one object lying down, not standing objects (:func:`lying_objects`).
"""

from __future__ import annotations

from collections.abc import Mapping

import cv2
import numpy as np
import numpy.typing as npt

from fetch_tidy.perception.camera import View
from fetch_tidy.perception.depth import TopView
from fetch_tidy.perception.geometric import GeometricEstimator, ObjectEstimate
from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT, object_info

#: Low cells make an object lying down only where they make a region after an opening of this
#: many cells (the thin rings of side faces and mislabelled edges at standing objects' borders go)...
OPEN = 5
#: ... of at least this share of its class's standing footprint.
MIN_SHARE = 0.5
#: A region's top (its median height) is within this share of one of its class's lying heights.
TOLERANCE = 0.25


def lying_heights(name: str) -> tuple[float, ...]:
    """The heights (m) an object of class ``name`` has lying on its faces or sides, where they are
    lower than it stands (none for flat boxes and tuna cans, which lie taller than they stand:
    lying down is not read from their height)."""
    info = object_info(name)
    return tuple(sorted({round(2 * e, 4) for e in info.half_extents if 2 * e < info.height}))


def lying_level(name: str) -> float:
    """Height (m) below which a cell labelled ``name`` is not the top of one standing there:
    halfway between its standing height and the tallest it lies (0: none)."""
    lies = lying_heights(name)
    return (object_info(name).height + lies[-1]) / 2 if lies else 0.0


#: :func:`lying_level` per class id of the semantic mask (0 for the ids of no object class).
_LEVELS = np.array([0.0] * SEG_FIRST_OBJECT + [lying_level(n) for n in OBJECT_NAMES], np.float32)


def lying_objects(
    view: TopView, counts: Mapping[str, int], top: GeometricEstimator
) -> tuple[npt.NDArray[np.uint8], list[ObjectEstimate]]:
    """(the class map without lying regions, the objects lying down) of ``view``.

    A region is of the class most of its cells have (the segmenter, which saw objects standing
    only, may give part of a box's face another class). Its cells are not fitted as standing
    objects; it is read as an object (:attr:`ObjectEstimate.standing` False) only while the
    standing objects left in the map fall short of ``counts`` (a region mislabelled on a shorter
    object of another class is dropped, not counted), the largest regions first.
    """
    classes = view.classes
    # A cell with no height is a pinhole the class map closed: low where its neighbours are (the
    # opening takes single ones in standing objects' tops).
    with np.errstate(invalid="ignore"):
        low = ((classes > 0) & ~(view.heights >= _LEVELS[classes])).astype(np.uint8)
    kernel = np.ones((OPEN, OPEN), np.uint8)
    n, labels = cv2.connectedComponents(cv2.morphologyEx(low, cv2.MORPH_OPEN, kernel))
    kept = classes.copy()
    found: list[tuple[int, ObjectEstimate]] = []
    for k in range(1, n):
        region = labels == k
        name = OBJECT_NAMES[int(np.bincount(classes[region]).argmax()) - SEG_FIRST_OBJECT]
        pose = _pose(top.cam, top.table_height, region)
        height = float(np.median(view.heights[region & np.isfinite(view.heights)]))
        near = any(abs(height - h) <= TOLERANCE * h for h in lying_heights(name))
        if not near or region.sum() < MIN_SHARE * top.expected_area(name, pose[:2]):
            continue
        # The region with the low cells along its edge the opening took off.
        cells = cv2.dilate(region.astype(np.uint8), kernel).astype(bool) & (low > 0)
        kept[cells] = 0
        e = ObjectEstimate(name, _pose(top.cam, top.table_height, cells), 0.0, int(cells.sum()), standing=False)
        found.append((e.pixels, e))
    if not found:  # the common look: nothing lying, the map as it was
        return kept, []
    standing: dict[str, int] = {}
    for b in top.find_blobs(kept):
        standing[b.name] = standing.get(b.name, 0) + b.by_area
    out: list[ObjectEstimate] = []
    for _, e in sorted(found, key=lambda f: -f[0]):  # the largest first
        if counts.get(e.name, 0) > standing.get(e.name, 0) + sum(o.name == e.name for o in out):
            out.append(e)
    return kept, out


def _pose(grid: View, z: float, cells: npt.NDArray[np.bool_]) -> npt.NDArray[np.float64]:
    """(x, y, yaw) of a blob of the top-down map: its middle and its long axis."""
    vs, us = np.nonzero(cells)
    uv = np.column_stack([us, vs]).astype(np.float64)
    mid = uv.mean(axis=0)
    w, vec = np.linalg.eigh(np.cov((uv - mid).T) if len(uv) > 2 else np.eye(2))
    axis = vec[:, int(np.argmax(w))]
    x, y = grid.ray_to_plane(mid, z)[:2]
    return np.array([x, y, float(np.arctan2(axis[1], axis[0]))])
