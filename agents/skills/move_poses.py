"""The poses of one pick-and-place: grasp, pre-grasp, place and pre-place, solved with IK and collision-checked."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from fetch_tidy.geometry import quat_yaw
from fetch_tidy.motion.collision import CollisionChecker
from fetch_tidy.motion.grasps import (
    FINGERTIP_BELOW_GRIP,
    Grasp,
    hand_quat,
    hand_yaw_of,
    place_yaws,
    top_down_grasps,
    wrap_angle,
)
from fetch_tidy.motion.ik import READY_SEED, ArmIK
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.table import Table

if TYPE_CHECKING:
    from fetch_tidy.agents.skills.pick_place_config import PickPlaceConfig

#: Clearance (metres) checked at the grasp and place poses, where the fingers work close to
#: the table and neighbours (they get there on straight lines, not planned transits).
CONTACT_CLEARANCE = 0.002
#: A grasp leaving the open fingers less room than this on each side of the object (metres) is
#: tried after every roomier one: there a heading error of a few degrees puts a finger on the
#: object's top (the gelatin box across its long side, 4.5 mm).
TIGHT_ROOM = 0.01
#: Why a grasp was refused when its pose touches the table or a neighbour.
IN_COLLISION = "grasp pose in collision"
#: The joint values of a place and its pre-place pose, and the hand's quaternion there.
PlacePoses = tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]


@dataclass(frozen=True)
class MovePlan:
    """The joint values of one move: pre-grasp, grasp, place and pre-place, and the hand at the place."""

    grasp: Grasp
    q_pre: npt.NDArray[np.float64]
    q_grasp: npt.NDArray[np.float64]
    q_place: npt.NDArray[np.float64]
    q_preplace: npt.NDArray[np.float64]
    place_quat: npt.NDArray[np.float64]


class MovePoses:
    """Solves and checks the poses of a move against the world the collision checker holds.

    Args:
        table: the table the objects stand on.
        ik: the arm's IK solver.
        checker: collision checker, synced by the caller to the believed world.
        config: the pick-and-place settings (lift, approach, place drop).
        joints: returns the robot's current torso + arm joint values.
        names: the believed class of each object slot.
    """

    def __init__(
        self,
        table: Table,
        ik: ArmIK,
        checker: CollisionChecker,
        config: PickPlaceConfig,
        joints: Callable[[], npt.NDArray[np.float64]],
        names: Sequence[str],
    ) -> None:
        self.names = list(names)
        self.ik = ik
        self.checker = checker
        self.config = config
        self.joints = joints
        self.table = table
        #: Objects in the way of every grasp or place pose of the last impossible move (they could move away).
        self.last_blockers: set[int] = set()
        #: Why each grasp or grasp + place pair the last :meth:`candidate` call turned down was refused.
        self.refusals: Counter[str] = Counter()
        #: How often grasps across each side (:attr:`Grasp.side`) of each object slot missed or
        #: slipped since the object was last placed: a side that failed is tried after the others.
        self.failed: dict[int, Counter[int]] = {}

    def missed(self, slot: int, grasp: Grasp) -> None:
        """The object in ``slot`` slipped from or was missed by ``grasp``: its side goes after the others."""
        self.failed.setdefault(slot, Counter())[grasp.side] += 1

    def placed(self, slot: int) -> None:
        """The object in ``slot`` stands somewhere new: its failed sides say nothing of it now."""
        self.failed.pop(slot, None)

    def free(
        self, q: npt.NDArray[np.float64], opening: float, ignore: tuple[int, ...], clearance: float | None = None
    ) -> bool:
        self.checker.set_fingers(opening)
        self.checker.ignore(ignore)
        return self.checker.is_free(q, clearance)

    def seeds(self, x: float, y: float) -> list[npt.NDArray[np.float64]]:
        # The ready pose turned toward the spot first: solutions stay on the elbow-up branch, whose
        # configurations connect by short, easy paths; the current pose only as a last resort.
        aimed = READY_SEED.copy()
        aimed[1] = math.atan2(y, x)
        return [aimed, READY_SEED, self.joints()]

    # ------------------------------------------------------------- planning
    def lift_height(self, slot: int) -> float:
        """How far to lift the object in ``slot``: its bottom clears the tallest other object by 3 cm."""
        others = [object_info(n).height for i, n in enumerate(self.names) if i != slot]
        return max([self.config.lift, *(h + 0.03 for h in others)])

    def candidate(
        self, slot: int, name: str, pose: npt.NDArray[np.float64], target: tuple[float, float, float]
    ) -> MovePlan | str:
        """The best grasp + place pair with collision-free IK solutions, or why there is none.

        Pairs are tried across the sides that failed on this object least often first
        (:attr:`failed`), grasps with room for the fingers (:data:`TIGHT_ROOM`) before tight
        ones, deepest grasp first, then with the least turn of the hand between pick and place
        (the carry then needs the smallest wrist motion).
        """
        info = object_info(name)
        cfg = self.config
        x, y, bottom = pose[:3]
        grasps = top_down_grasps(name, quat_yaw(pose[3:]))
        if not grasps:
            return f"{name} is wider than the gripper opens"
        gx, gy, gyaw = target
        heights = sorted({g.grip_height for g in grasps})
        pairs = [(g, yaw) for g in grasps for yaw in place_yaws(g, gyaw, info.symmetric)]
        failed = self.failed.get(slot, Counter())
        pairs.sort(
            key=lambda p: (
                failed[p[0].side],
                p[0].room < TIGHT_ROOM,
                heights.index(p[0].grip_height),
                abs(wrap_angle(p[1] - p[0].hand_yaw)),
            )
        )
        rise = info.height + cfg.approach + FINGERTIP_BELOW_GRIP
        why = "no collision-free top-down grasp"
        blockers: set[int] = set()
        self.refusals = Counter()
        picks: dict[int, tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | str] = {}
        for g, yaw in pairs:
            key = id(g)
            if key not in picks:
                picks[key] = self._pick_poses(slot, g, np.array([x, y, bottom]), rise, blockers)
                refused = picks[key]
                if isinstance(refused, str):
                    self.refusals[refused] += 1
                    why = why if refused == IN_COLLISION else refused
            pick = picks[key]
            if isinstance(pick, str):
                continue
            q_grasp, q_pre = pick
            # As planned, the grasp spot sits centred between the fingers at the grasp height.
            placed = self.place(slot, g, (gx, gy), yaw, g.held_offset, g.grip_height, q_grasp)
            if isinstance(placed, str):
                self.refusals[placed] += 1
                why = placed
                continue
            return MovePlan(g, q_pre, q_grasp, *placed)
        self.last_blockers = (self.last_blockers | blockers) - {slot}
        return why

    def _pick_poses(
        self, slot: int, g: Grasp, at: npt.NDArray[np.float64], rise: float, blockers: set[int]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | str:
        """Grasp and pre-grasp joint values of ``g`` for an object standing at ``at`` (x, y, bottom),
        or why there are none (the objects in the way are added to ``blockers``)."""
        quat = hand_quat(g.hand_yaw)
        grasp_pos = g.grip_site(at, g.hand_yaw)
        r = self.ik.solve_seeds(grasp_pos, quat, self.seeds(float(grasp_pos[0]), float(grasp_pos[1])))
        if not r.converged:
            return "no IK solution for the grasp"
        if not self.free(r.q, g.opening, (slot,), CONTACT_CLEARANCE):
            blockers.update(self.checker.blocking_slots(r.q, CONTACT_CLEARANCE))
            return IN_COLLISION
        pre = self.ik.solve(grasp_pos + [0, 0, rise - g.grip_height], quat, r.q)
        if not pre.converged or not self.free(pre.q, g.opening, ()):
            if pre.converged:
                blockers.update(self.checker.blocking_slots(pre.q))
            return "pre-grasp pose unreachable or in collision"
        return r.q, pre.q

    def place(
        self,
        slot: int,
        g: Grasp,
        goal_xy: tuple[float, float],
        hand_yaw: float,
        offset_xy: npt.NDArray[np.float64],
        height: float,
        seed: npt.NDArray[np.float64] | None,
    ) -> PlacePoses | str:
        """Place and pre-place joint values and the hand quaternion that set the object down at ``goal_xy``.

        ``offset_xy`` is the object's position in the hand's frame (turning with the hand yaw)
        and ``height`` the grip site above the object's bottom, both as held. IK starts from
        ``seed`` first (the arm as it grasps: the carry then needs the least joint motion), then
        from the ready pose turned toward the spot; ``seed`` None starts from the ready pose.
        """
        c, s_ = math.cos(hand_yaw), math.sin(hand_yaw)
        shift = np.array([c * offset_xy[0] - s_ * offset_xy[1], s_ * offset_xy[0] + c * offset_xy[1]])
        place_pos = np.array(
            [goal_xy[0] - shift[0], goal_xy[1] - shift[1], self.table.height + height + self.config.place_drop]
        )
        pq = hand_quat(hand_yaw)
        seeds = self.seeds(goal_xy[0], goal_xy[1])
        place = self.ik.solve_seeds(place_pos, pq, seeds if seed is None else [seed, *seeds])
        if not place.converged:
            return "no IK solution for the place pose"
        if not self.free(place.q, g.opening, (slot,), CONTACT_CLEARANCE):
            self.last_blockers |= self.checker.blocking_slots(place.q, CONTACT_CLEARANCE)
            return "no collision-free place pose"
        for lift in (self.lift_height(slot), self.config.lift):  # as high as the carry goes, else the minimum
            preplace = self.ik.solve(place_pos + [0, 0, lift], pq, place.q)
            if preplace.converged and self.free(preplace.q, g.opening, (slot,)):
                return place.q, preplace.q, pq
            if preplace.converged:
                self.last_blockers |= self.checker.blocking_slots(preplace.q)
        return "the spot above the place pose is unreachable or taken"

    def replan_place(
        self,
        slot: int,
        name: str,
        g: Grasp,
        target: tuple[float, float, float],
        poses: npt.NDArray[np.float64],
        from_arm: bool = True,
    ) -> PlacePoses | None:
        """The place poses for the object as it is actually held (it may turn or slide as the fingers
        close); IK starts from the arm as it is, or with ``from_arm`` False from the ready pose
        (another arm configuration of the same place pose, when none can be reached from this one)."""
        held = poses[slot]
        grip, quat = self.ik.grip_pose(self.joints())
        hand = hand_yaw_of(quat)
        c, s_ = math.cos(hand), math.sin(hand)
        d = held[:2] - grip[:2]
        offset_xy = np.array([c * d[0] + s_ * d[1], -s_ * d[0] + c * d[1]])  # in the hand's yaw frame
        height = float(grip[2] - held[2])
        turn = wrap_angle(quat_yaw(held[3:]) - hand)  # object yaw relative to the hand
        if object_info(name).symmetric:
            yaws = sorted(place_yaws(g, target[2], True), key=lambda y: abs(wrap_angle(y - hand)))
        else:
            yaws = [wrap_angle(target[2] - turn)]
        self.checker.hold(None)  # place checks ignore the held object's slot anyway
        seed = self.joints() if from_arm else None
        for yaw in yaws:
            placed = self.place(slot, g, (target[0], target[1]), yaw, offset_xy, height, seed)
            if not isinstance(placed, str):
                return placed
        return None
