"""Top-down views of the table from a depth image: where the objects stand, in table coordinates.

A depth camera gives every pixel's 3-D point. Points above the table top, labelled with their
object class by the (coarser) semantic mask, are dropped onto a grid over the table
(:class:`TableGrid`). The result is an orthographic class map: an object's blob there is its
footprint, free of the perspective that makes tall objects lean in a camera image, and at the
depth image's resolution rather than the segmenter's. The same silhouette fit then reads poses
from it (:class:`~fetch_tidy.perception.geometric.GeometricEstimator` with the grid as its view).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from fetch_tidy.perception.camera import Camera
from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT, SEG_ROBOT
from fetch_tidy.scene.table import Table

Array = npt.NDArray[np.float64]

#: Nothing resting on the table is taller than this, metres (the tallest object is 21 cm).
RESTING_MAX = 0.25


@dataclass(frozen=True)
class TableGrid:
    """An orthographic view straight down on the table: pixel (u, v) is the cell at
    ``x = x0 + (u + 0.5) * res``, ``y = y0 + (v + 0.5) * res`` (heights are ignored).

    It has the view interface the geometric estimator needs (``project``, ``ray_to_plane``, ``size``).
    """

    x0: float
    y0: float
    res: float
    size: tuple[int, int]

    @classmethod
    def over(cls, table: Table, res: float = 0.004) -> TableGrid:
        """A grid of ``res`` metres per cell over the whole table top."""
        (cx, cy), (hx, hy) = table.center, table.half_size
        return cls(cx - hx, cy - hy, res, (int(np.ceil(2 * hx / res)), int(np.ceil(2 * hy / res))))

    def project(self, points: npt.ArrayLike) -> Array:
        """(N, 3) world points -> (N, 2) grid coordinates (pixel centres at integers)."""
        p = np.asarray(points, dtype=np.float64)
        return np.column_stack([(p[:, 0] - self.x0) / self.res - 0.5, (p[:, 1] - self.y0) / self.res - 0.5])

    def ray_to_plane(self, uv: npt.ArrayLike, z: float) -> Array:
        """The world point (3,) over grid pixel ``uv`` at height ``z``."""
        u, v = np.asarray(uv, dtype=np.float64)
        return np.array([self.x0 + (u + 0.5) * self.res, self.y0 + (v + 0.5) * self.res, z])


@dataclass(frozen=True)
class TopView:
    """The table seen straight down from a depth image (:func:`class_map`).

    Attributes:
        classes: (H, W) object class id of every grid cell (0 where none stands).
        hidden: (H, W) cells the camera did not see (no point of the table or of a resting object).
        heights: (H, W) height above the table of the highest object point in each cell, metres
            (NaN where no point fell: no object, or a pinhole the class map closed).
    """

    classes: npt.NDArray[np.uint8]
    hidden: npt.NDArray[np.bool_]
    heights: npt.NDArray[np.float32]


def class_map(
    depth: npt.NDArray[np.floating],
    cam: Camera,
    mask: npt.NDArray[np.integer],
    grid: TableGrid,
    table_height: float,
    min_height: float = 0.004,
    max_height: float = 0.60,
    class_heights: Mapping[int, float] | None = None,
) -> TopView:
    """The object class of every grid cell (0 where none stands), from a depth image, the cells
    hidden from the camera (no point of the table or of a resting object seen there) and the
    height of each cell's top.

    Args:
        depth: (H, W) metres along the optical axis, seen by ``cam`` (at ``cam.size``).
        mask: semantic mask of the same view, at any size of the same aspect ratio (nearest pixel).
        grid: the table grid to fill.
        table_height: height of the table top, metres.
        min_height / max_height: only points this far above the table count (not the table
            itself; an object held up in the hand still does).
        class_heights: height per class id; a point of a class higher above the table than that
            (plus 2 cm) is dropped: for objects resting on the table, it is something else
            mislabelled (the arm over the table, which the segmenter rarely saw).
    """
    pw, labels = _points(depth, cam, mask)
    height = pw[:, 2] - table_height
    keep = (height > min_height) & (height < max_height) & (labels >= SEG_FIRST_OBJECT)
    if class_heights is not None:
        limit = np.full(int(labels.max()) + 1, max_height)
        for cls, h_cls in class_heights.items():
            if cls < len(limit):
                limit[cls] = h_cls + 0.02
        keep &= height < limit[labels]
    # Cells the camera saw down to the table or to a resting object; the others are hidden (the
    # arm, or an object held up, stands in the way). The arm's own points never count as seen,
    # however low it hovers: what they cover is hidden.
    seen = _seen(grid, pw[(height > -0.01) & (height < RESTING_MAX) & (labels != SEG_ROBOT)])
    closed, tops = _draw(grid, pw[keep], labels[keep], height[keep])
    return TopView(closed, ~seen & (closed == 0), tops)


def _points(
    depth: npt.NDArray[np.floating], cam: Camera, mask: npt.NDArray[np.integer]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.integer]]:
    """The world point of every depth pixel and its label in ``mask`` (nearest pixel)."""
    d = np.asarray(depth, dtype=np.float64)
    h, w = d.shape
    if (w, h) != tuple(cam.size):
        raise ValueError(f"depth of shape {d.shape}; the camera's image is {cam.size[0]}x{cam.size[1]}")
    pc = cam.pixel_rays * d.reshape(-1, 1)
    R, t = cam.T[:3, :3], cam.T[:3, 3]
    pw = (pc - t) @ R  # camera -> world: R^T (p - t)
    mh, mw = mask.shape
    labels = np.asarray(mask)[(np.arange(h) * mh // h)[:, None], (np.arange(w) * mw // w)[None, :]].ravel()
    return pw, labels


def _seen(grid: TableGrid, points: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
    """The grid cells ``points`` fall in, their pinholes closed."""
    gw, gh = grid.size
    low = np.round(grid.project(points)).astype(np.int64)
    low = low[(low[:, 0] >= 0) & (low[:, 0] < gw) & (low[:, 1] >= 0) & (low[:, 1] < gh)]
    hits = np.zeros((gh, gw), np.uint8)
    hits[low[:, 1], low[:, 0]] = 1
    seen: npt.NDArray[np.bool_] = cv2.morphologyEx(hits, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8)) > 0
    return seen


def _draw(
    grid: TableGrid, points: npt.NDArray[np.float64], labels: npt.NDArray[np.integer], height: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32]]:
    """The class of the highest point in each cell (pinholes closed class by class) and that height."""
    gw, gh = grid.size
    g = np.round(grid.project(points)).astype(np.int64)
    inside = (g[:, 0] >= 0) & (g[:, 0] < gw) & (g[:, 1] >= 0) & (g[:, 1] < gh)
    out = np.zeros((gh, gw), np.uint8)
    order = np.argsort(height[inside])  # higher points drawn last: the top a cell shows wins
    gi = g[inside][order]
    out[gi[:, 1], gi[:, 0]] = labels[inside][order]
    tops = np.full((gh, gw), np.nan, np.float32)
    tops[gi[:, 1], gi[:, 0]] = height[inside][order]
    # Close the pinholes between projected points, class by class, without growing into others.
    closed = out.copy()
    kernel = np.ones((3, 3), np.uint8)
    for cls in np.unique(out[out > 0]):
        grown = cv2.morphologyEx((out == cls).astype(np.uint8), cv2.MORPH_CLOSE, kernel).astype(bool)
        closed[grown & (closed == 0)] = cls
    return closed, tops
