"""Object footprints on the table as oriented rectangles, and whether two of them overlap."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from fetch_tidy.scene.catalog import object_info

Pose2 = tuple[float, float, float]  # x, y, yaw (metres, radians)


def footprint_corners(name: str, pose: Pose2, grow: float = 0.0) -> npt.NDArray[np.float64]:
    """Corners (k, 2) of ``name``'s footprint polygon at ``pose``, each side pushed out by ``grow`` metres.

    Boxes and bottles are their rectangle (4 corners); cylinders an octagon around
    their circle, the same at any yaw.
    """
    info = object_info(name)
    if info.shape == "cylinder":
        r = (info.half_extents[0] + grow) / math.cos(math.pi / 8)
        a = np.arange(8) * math.pi / 4 + math.pi / 8
        return np.stack([r * np.cos(a), r * np.sin(a)], axis=1) + np.array(pose[:2])
    hx, hy = info.half_extents
    hx, hy = hx + grow, hy + grow
    c, s = math.cos(pose[2]), math.sin(pose[2])
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array(pose[:2])


def footprints_overlap(name_a: str, pose_a: Pose2, name_b: str, pose_b: Pose2, clearance: float = 0.0) -> bool:
    """True when two footprints, each grown by ``clearance / 2`` (negative: shrunk), intersect.

    Separating-axis test on the two convex polygons (:func:`overlaps_along` at one spot).
    """
    return bool(overlaps_along(name_a, np.array(pose_a[:2]), pose_a[2], name_b, pose_b, clearance)[0])


def overlaps_along(
    name_a: str, spots: npt.NDArray[np.float64], yaw: float, name_b: str, pose_b: Pose2, clearance: float = 0.0
) -> npt.NDArray[np.bool_]:
    """:func:`footprints_overlap` of ``name_a`` at each of ``spots`` (M, 2), all at heading ``yaw``,
    with ``name_b`` at ``pose_b``: (M,) bools, the same separating-axis test done for every spot at once."""
    spots = np.asarray(spots, dtype=np.float64).reshape(-1, 2)
    a = footprint_corners(name_a, (0.0, 0.0, yaw), clearance / 2)
    b = footprint_corners(name_b, pose_b, clearance / 2)
    apart = np.zeros(len(spots), bool)
    for poly in (a, b):
        for edge in np.roll(poly, -1, axis=0) - poly:
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            shift = spots @ axis
            apart |= (pa.max() + shift < pb.min()) | (pb.max() < pa.min() + shift)
    return ~apart
