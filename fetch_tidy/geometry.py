"""Small rigid-body helpers: yaw quaternions, tilt from upright, relative poses, camera look-at (wxyz quaternions)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


def quat_mat(q: npt.ArrayLike) -> Array:
    """Rotation matrix (3, 3) of a quaternion (w, x, y, z)."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(q, dtype=np.float64))
    return mat.reshape(3, 3)


def yaw_quat(yaw: float) -> Array:
    """Quaternion (w, x, y, z) of a rotation by ``yaw`` radians about +z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def relative_pose(
    frame_pos: npt.ArrayLike, frame_quat: npt.ArrayLike, pos: npt.ArrayLike, quat: npt.ArrayLike
) -> tuple[Array, Array]:
    """Pose (position (3,), quaternion (4,)) of a body at ``pos, quat`` in the frame at ``frame_pos, frame_quat``."""
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, np.asarray(frame_quat, dtype=np.float64))
    rel_pos = np.zeros(3)
    mujoco.mju_rotVecQuat(rel_pos, np.asarray(pos, dtype=np.float64) - np.asarray(frame_pos, dtype=np.float64), inv)
    rel_quat = np.zeros(4)
    mujoco.mju_mulQuat(rel_quat, inv, np.asarray(quat, dtype=np.float64))
    return rel_pos, rel_quat


def compose_pose(
    frame_pos: npt.ArrayLike, frame_quat: npt.ArrayLike, rel_pos: npt.ArrayLike, rel_quat: npt.ArrayLike
) -> tuple[Array, Array]:
    """World pose of a body held at ``rel_pos, rel_quat`` in the frame at ``frame_pos, frame_quat``."""
    pos = np.zeros(3)
    mujoco.mju_rotVecQuat(pos, np.asarray(rel_pos, dtype=np.float64), np.asarray(frame_quat, dtype=np.float64))
    quat = np.zeros(4)
    mujoco.mju_mulQuat(quat, np.asarray(frame_quat, dtype=np.float64), np.asarray(rel_quat, dtype=np.float64))
    return np.asarray(frame_pos, dtype=np.float64) + pos, quat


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
