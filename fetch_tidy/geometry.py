"""Small rigid-body helpers: yaw quaternions, tilt from upright, camera look-at (wxyz quaternions)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


def yaw_quat(yaw: float) -> Array:
    """Quaternion (w, x, y, z) of a rotation by ``yaw`` radians about +z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def quat_yaw(q: npt.ArrayLike) -> float:
    """Heading (radians) of a body's x axis about +z, from its quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(q, dtype=np.float64)
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def quat_tilt(q: npt.ArrayLike) -> float:
    """Angle (radians) between the body's z axis and world +z: 0 when upright."""
    w, x, y, z = np.asarray(q, dtype=np.float64)
    cz = 1 - 2 * (x * x + y * y)
    return math.acos(max(-1.0, min(1.0, cz)))


def look_at_quat(pos: npt.ArrayLike, target: npt.ArrayLike, up: npt.ArrayLike = (0.0, 0.0, 1.0)) -> Array:
    """Orientation of a MuJoCo camera at ``pos`` looking at ``target`` (camera looks along -z, y up)."""
    p, t, u = (np.asarray(v, dtype=np.float64) for v in (pos, target, up))
    f = t - p
    f /= np.linalg.norm(f)
    x = np.cross(f, u)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("camera looks along its up vector")
    x /= np.linalg.norm(x)
    y = np.cross(x, f)
    mat = np.column_stack([x, y, -f])
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, mat.reshape(-1))
    return q
