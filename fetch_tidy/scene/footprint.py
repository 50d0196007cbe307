"""Object footprints on the table as oriented rectangles, and whether two of them overlap."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from fetch_tidy.scene.catalog import object_info

Pose2 = tuple[float, float, float]  # x, y, yaw (metres, radians)


def footprint_corners(name: str, pose: Pose2, grow: float = 0.0) -> npt.NDArray[np.float64]:
    """Corners (4, 2) of ``name``'s footprint at ``pose``, each side pushed out by ``grow`` metres."""
    hx, hy = object_info(name).half_extents
    hx, hy = hx + grow, hy + grow
    c, s = math.cos(pose[2]), math.sin(pose[2])
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array(pose[:2])


def footprints_overlap(name_a: str, pose_a: Pose2, name_b: str, pose_b: Pose2, clearance: float = 0.0) -> bool:
    """True when two footprints, each grown by ``clearance / 2`` (negative: shrunk), intersect.

    Separating-axis test on the two rectangles.
    """
    a = footprint_corners(name_a, pose_a, clearance / 2)
    b = footprint_corners(name_b, pose_b, clearance / 2)
    for poly in (a, b):
        for k in range(2):
            edge = poly[k + 1] - poly[k]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True
