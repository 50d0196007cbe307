"""Reading the objects on the table from one camera: classes and counts from the segmented RGB,
poses from the depth image's top-down class map (or from the mask's silhouettes without depth)."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping

import numpy as np
import numpy.typing as npt

from fetch_tidy.perception.camera import Camera
from fetch_tidy.perception.depth import TableGrid, class_map
from fetch_tidy.perception.estimators import ReaderEntry, ReaderRequest
from fetch_tidy.perception.geometric import GeometricEstimator, ObjectEstimate
from fetch_tidy.perception.lying import lying_objects
from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT, object_info
from fetch_tidy.scene.table import Table


class TableReader:
    """Objects on the table (class, (x, y, yaw)) from an RGB image and, optionally, a depth image.

    Counting is done in the camera image (blobs of the segmentation, split by typical areas); poses
    come from the depth image when one is given, where a blob of the top-down map takes another of
    a class's counted objects only while its area holds one more
    (:data:`~fetch_tidy.perception.geometric.SPLIT_SHARE`), so a box the image counts twice, its
    side face in view, is found once.

    Args:
        segment: RGB image -> semantic mask at the RGB camera's size.
        rgb_cam: the camera at the segmenter's image size.
        table: the table.
        areas: typical visible area per class id in the RGB image, pixels.
        shapes: object model points per class (see :func:`~fetch_tidy.perception.geometric.model_shapes`).
        depth_cam: the same camera at the depth image's size (None: poses from the mask).
        grid_res: metres per cell of the top-down class map.
    """

    def __init__(
        self,
        segment: Callable[[npt.NDArray[np.uint8]], npt.NDArray[np.uint8]],
        rgb_cam: Camera,
        table: Table,
        areas: Mapping[int, float],
        shapes: Mapping[str, npt.NDArray[np.float64]],
        depth_cam: Camera | None = None,
        grid_res: float = 0.004,
    ) -> None:
        self.segment = segment
        self.table = table
        self.image = GeometricEstimator(rgb_cam, table.height, areas, shapes)
        self.depth_cam = depth_cam
        self.grid = TableGrid.over(table, grid_res)
        self.top = GeometricEstimator(self.grid, table.height, {}, shapes)
        self.class_heights = {SEG_FIRST_OBJECT + i: object_info(n).height for i, n in enumerate(OBJECT_NAMES)}

    def counts(self, mask: npt.NDArray[np.integer]) -> dict[str, int]:
        """Objects per class in a semantic mask of the RGB view."""
        out: Counter[str] = Counter()
        for b in self.image.find_blobs(mask):
            out[b.name] += b.by_area
        return dict(out)

    def read(
        self,
        rgb: npt.NDArray[np.uint8],
        depth: npt.NDArray[np.floating] | None = None,
        counts: Mapping[str, int] | None = None,
        resting: bool = True,
    ) -> tuple[npt.NDArray[np.uint8], list[ObjectEstimate]]:
        """(semantic mask, objects) of one view; ``counts`` (objects per class known to be there)
        default to the ones counted in the image. A class the counts leave out has none: a few
        cells of the top-down map labelled with it at another object's edge are not an object.
        ``resting``: every object rests on the table (depth points higher than their class's
        height are dropped, and an object lying down is read as one, with ``standing`` False:
        :mod:`~fetch_tidy.perception.lying`); False while one is held up."""
        mask = self.segment(rgb)
        given = self.counts(mask) if counts is None else counts
        counts = {name: int(given.get(name, 0)) for name in OBJECT_NAMES}
        if depth is None or self.depth_cam is None:
            return mask, self.image.estimate(mask, counts)
        heights = self.class_heights if resting else None
        view = class_map(depth, self.depth_cam, mask, self.grid, self.table.height, class_heights=heights)
        if not resting:
            return mask, self.top.estimate(view.classes, counts, view.hidden)
        standing, lying = lying_objects(view, counts, self.top)
        for e in lying:
            counts[e.name] -= 1
        return mask, self.top.estimate(standing, counts, view.hidden) + lying


def _geometric(request: ReaderRequest) -> TableReader:
    return TableReader(
        request.segment, request.camera, request.table, request.areas, request.shapes, request.depth_camera
    )


#: Its registration (:data:`~fetch_tidy.perception.estimators.TABLE_READERS`).
GEOMETRIC = ReaderEntry(_geometric)
