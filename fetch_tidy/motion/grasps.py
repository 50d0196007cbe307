"""Top-down grasps of the Fetch gripper: where the grip site goes and which way the fingers close."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from fetch_tidy import constants as C
from fetch_tidy.geometry import yaw_quat
from fetch_tidy.motion.ik import TOP_DOWN_QUAT
from fetch_tidy.scene.catalog import object_info

#: Distance from the grip site down to the fingertips when the gripper points down, metres.
FINGERTIP_BELOW_GRIP = 0.0185
#: Widest object the fingers close on with room to spare (they open to 10.2 cm), metres.
MAX_GRASP_WIDTH = 0.092
#: Fingertips stop this far above the table, metres.
TIP_CLEARANCE = 0.008
#: How far the fingertips reach down from an object's top, metres: deepest first (the firmest
#: hold); shallower grasps lift the palm over taller neighbours.
GRASP_DEPTHS = (0.05, 0.035, 0.02)


def hand_quat(yaw: float) -> npt.NDArray[np.float64]:
    """Gripper orientation (w, x, y, z) pointing down, turned by ``yaw`` about +z; yaw 0 closes along world y."""
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, yaw_quat(yaw), TOP_DOWN_QUAT)
    return out


def hand_yaw_of(quat: npt.ArrayLike) -> float:
    """Yaw of a (near) top-down gripper orientation: the inverse of :func:`hand_quat`."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=np.float64))
    y_axis = mat.reshape(3, 3)[:, 1]  # the fingers' closing direction, (-sin, cos) of the yaw
    return math.atan2(-y_axis[0], y_axis[1])


def wrap_angle(angle: float) -> float:
    """``angle`` in (-pi, pi]."""
    a = math.fmod(angle + math.pi, 2 * math.pi)
    if a <= 0:
        a += 2 * math.pi
    return a - math.pi


@dataclass(frozen=True)
class Grasp:
    """A top-down grasp of one object.

    Attributes:
        hand_yaw: gripper yaw (radians, in (-pi, pi]); fingers close along (-sin, cos) of it.
        offset: hand yaw minus object yaw at the grasp (in (-pi, pi]); the place yaw is goal yaw plus this.
        grip_height: grip-site height above the object's bottom, metres.
        width: object width between the fingers, metres.
        point: where the fingers close, (x, y) in the object's body frame (its footprint centre
            for most objects, the handle of the drill).
    """

    hand_yaw: float
    offset: float
    grip_height: float
    width: float
    point: tuple[float, float] = (0.0, 0.0)

    def grip_site(self, at: npt.ArrayLike, hand_yaw: float) -> npt.NDArray[np.float64]:
        """The grip site's position for the object's footprint centre at ``at`` (x, y, bottom z),
        held by this grasp with the hand at ``hand_yaw`` (the object then has yaw ``hand_yaw - offset``)."""
        at = np.asarray(at, dtype=np.float64)
        yaw = hand_yaw - self.offset
        c, s = math.cos(yaw), math.sin(yaw)
        px, py = self.point
        return at + [c * px - s * py, s * px + c * py, self.grip_height]

    @property
    def held_offset(self) -> npt.NDArray[np.float64]:
        """The object's footprint centre in the hand's yaw frame, as this grasp holds it, (2,)."""
        c, s = math.cos(self.offset), math.sin(self.offset)
        px, py = self.point
        return -np.array([c * px + s * py, -s * px + c * py])

    @property
    def opening(self) -> float:
        """Per-finger opening (metres) for the approach: the width plus 1.5 cm a side, capped."""
        return min(C.FINGER_OPEN, self.width / 2 + 0.015)

    @property
    def room(self) -> float:
        """Room (metres) the open fingers leave on each side of the object as they go down."""
        return self.opening - self.width / 2

    @property
    def side(self) -> int:
        """Which of the object's sides the fingers close across: the hand's turn from the object
        in whole degrees, modulo a half turn (the two hands of one side close the same way)."""
        return round(math.degrees(self.offset)) % 180


def grip_heights(name: str) -> list[float]:
    """Grip-site heights above the object's bottom for top-down grasps of ``name``, metres, deepest first."""
    info = object_info(name)
    h = info.height if info.grasp_spot is None else info.grasp_spot.top
    tips = sorted({round(max(TIP_CLEARANCE, h - d), 4) for d in GRASP_DEPTHS})
    return [t + FINGERTIP_BELOW_GRIP for t in tips]


def top_down_grasps(name: str, yaw: float, n_symmetric: int = 4) -> list[Grasp]:
    """Candidate top-down grasps of ``name`` standing with heading ``yaw``, best first.

    Boxes and bottles are closed across a side narrower than :data:`MAX_GRASP_WIDTH`
    (the narrower side first), from either side (hand yaws half a turn apart: the
    fingers look the same, but the object then turns with the hand differently);
    rotationally symmetric objects at ``2 * n_symmetric`` headings; an object with a
    grasp spot (the drill) there, from either side. An empty list means the object is
    too wide for the gripper.
    """
    info = object_info(name)
    hx, hy = info.half_extents
    spot = info.grasp_spot
    out = []
    for z in grip_heights(name):
        if spot is not None:
            if spot.width > MAX_GRASP_WIDTH:
                return []
            for flip in (0.0, math.pi):
                hand = wrap_angle(yaw + spot.across - math.pi / 2 + flip)
                out.append(Grasp(hand, wrap_angle(hand - yaw), z, spot.width, (spot.x, spot.y)))
            continue
        if info.symmetric:
            if 2 * hx > MAX_GRASP_WIDTH:
                return []
            hands = [math.pi / 2 + k * math.pi / n_symmetric for k in range(2 * n_symmetric)]  # close along x first
            out += [Grasp(wrap_angle(h), wrap_angle(h - yaw), z, 2 * hx) for h in hands]
            continue
        for width, direction in sorted([(2 * hx, 0.0), (2 * hy, math.pi / 2)]):
            if width > MAX_GRASP_WIDTH:
                continue
            for flip in (0.0, math.pi):
                # Fingers close along the hand's y axis: hand yaw = closing direction - pi/2.
                hand = wrap_angle(yaw + direction - math.pi / 2 + flip)
                out.append(Grasp(hand, wrap_angle(hand - yaw), z, width))
    return out


def place_yaws(grasp: Grasp, goal_yaw: float, symmetric: bool, n_symmetric: int = 4) -> list[float]:
    """Hand yaws that put the held object at ``goal_yaw`` (any of several for a symmetric object)."""
    if symmetric:
        return [wrap_angle(math.pi / 2 + k * math.pi / n_symmetric) for k in range(2 * n_symmetric)]
    return [wrap_angle(goal_yaw + grasp.offset)]
