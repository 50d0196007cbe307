"""Pick one object and place it at a target pose: IK, RRT-Connect transits, straight approaches, a friction grasp."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import partial

import numpy as np
import numpy.typing as npt

from fetch_tidy import constants as C
from fetch_tidy.agents.skills.arm_motion import ArmMotion
from fetch_tidy.agents.skills.executor import ArmExecutor
from fetch_tidy.agents.skills.move_poses import MovePlan, MovePoses, PlacePoses
from fetch_tidy.agents.skills.move_record import GraspTry, MoveReport, Outcome, Sighting
from fetch_tidy.agents.skills.pick_place_config import PickPlaceConfig
from fetch_tidy.errors import ConfigError
from fetch_tidy.geometry import compose_pose, quat_tilt, quat_yaw, relative_pose
from fetch_tidy.motion.collision import CollisionChecker
from fetch_tidy.motion.grasps import (
    FINGERTIP_BELOW_GRIP,
    Grasp,
    hand_quat,
)
from fetch_tidy.motion.ik import ArmIK
from fetch_tidy.motion.planner import MotionPlanner, PlanResult
from fetch_tidy.scene.builder import Scene
from fetch_tidy.scene.catalog import object_info

#: Directions a held object is lifted in, degrees above the horizontal: straight up first; where
#: the arm cannot go straight up (an object close to the robot), up and away from its base.
LIFT_ELEVATIONS = (90.0, 60.0, 45.0)
#: Another arm configuration of a place pose is tried only if some joint differs by more than this (radians).
OTHER_GOAL_MIN_RAD = 0.2


def _lift_vector(at: npt.NDArray[np.float64], height: float, elevation_deg: float) -> npt.NDArray[np.float64]:
    """A lift that gains ``height`` at ``elevation_deg`` above the horizontal, leaning away from the
    robot's base (at the origin) when not straight up."""
    e = math.radians(elevation_deg)
    radial = np.array([at[0], at[1], 0.0]) / max(1e-9, float(np.hypot(at[0], at[1])))
    return height * (np.array([0.0, 0.0, 1.0]) + radial * math.cos(e) / math.sin(e))


class PickPlace:
    """Moves objects one at a time with the env's robot.

    The world it avoids is what the agent believes: object poses from ``perceive``
    (the simulator's truth for an oracle, camera estimates otherwise). The robot
    state comes from its joints.

    Args:
        executor: drives the env.
        perceive: returns the believed poses (n, 7) (x, y, z, qw, qx, qy, qz) of the believed objects.
        config: skill settings.
        seed: seed of the motion planner.
        ik: an IK solver to share (building one compiles the robot model).
        names / scene: the believed objects (class per slot) and the scene model the collision
            checks run in. Default scene: the robot's own model (:attr:`Robot.workspace`) holding
            ``names`` in its first slots. Attach grasping welds the env's own slots, so it takes
            the default (the oracle's names are the env's slots).
        track_held: while an object is held, its believed pose follows the hand from where it was
            at the grasp (:meth:`held_pose`), whatever ``perceive`` says; for a perceiver that
            cannot see the object in the hand.
        look_from: joints (torso + arm) the empty hand goes to after a try that moved the robot
            and did not place (a missed grasp, a slip), before the next look: out of the cameras'
            view, so the hand hovering where it missed does not hide the object it may have pushed.
            None: look from where the try left the hand (a perceiver the arm does not hide from,
            such as the oracle's).
        look_for: after a failed try (from ``look_from``), looks for the object in the slot it is
            given, which the try may have pushed any distance: what it found (:class:`Sighting`).
            One not seen standing (knocked off the table, fallen where the camera cannot read
            it, lying on its side) is not tried again at where it was believed: the move ends
            with what the look found as its reason, and later moves of it are refused until a
            look finds it standing. None: every failed try is retried (a perceiver that always
            sees the truth).
    """

    def __init__(
        self,
        executor: ArmExecutor,
        perceive: Callable[[], npt.NDArray[np.float64]],
        names: Sequence[str],
        config: PickPlaceConfig | None = None,
        seed: int = 0,
        ik: ArmIK | None = None,
        scene: Scene | None = None,
        track_held: bool = False,
        look_from: npt.ArrayLike | None = None,
        look_for: Callable[[int], Sighting] | None = None,
    ) -> None:
        self.executor = executor
        self.look_from = None if look_from is None else np.asarray(look_from, dtype=np.float64)
        self.look_for = look_for
        self._unseen: set[int] = set()  # objects a failed try lost, not seen standing since
        self._perceive = perceive
        self.config = config or PickPlaceConfig()
        robot = executor.robot
        if scene is not None and self.config.grasp == "attach":
            raise ConfigError("grasp='attach' welds the env's own object slots; it needs the env's scene (scene=None)")
        self.names = list(names)
        # The world the moves are checked in: the robot's own model holding the objects it is told of.
        self.scene = robot.workspace.believed(self.names) if scene is None else scene
        self.track_held = track_held
        self._held: tuple[int, npt.NDArray[np.float64], npt.NDArray[np.float64]] | None = None
        self._closed_at = -1  # control step at which the fingers last closed in the current attempt
        self._lift_elevation = 90.0  # direction of the current attempt's lift, degrees above the horizontal
        self.ik = ik or ArmIK()
        self.checker = CollisionChecker(self.scene, self.config.clearance)
        self.checker.held_clearance = self.config.carry_clearance
        self.planner = MotionPlanner(self.checker, robot.arm.lower, robot.arm.upper, self.config.planner, seed)
        #: The arm's motions: planned transits and straight lines of the grip site.
        self.motion = ArmMotion(executor, self.ik, self.checker, self.planner, self.config.line_mps)
        #: Grasp, place and lift poses of a move, solved and checked against the believed world.
        self.poses = MovePoses(
            robot.config.table, self.ik, self.checker, self.config, lambda: self.executor.q, self.names
        )

    @property
    def holding(self) -> int | None:
        """Slot of the object held (tracked from the grasp on), else None."""
        return None if self._held is None else self._held[0]

    def held_pose(self) -> npt.NDArray[np.float64] | None:
        """Pose (7,) of the held object where the hand carries it, as it sat at the grasp (None if
        nothing is held)."""
        if self._held is None:
            return None
        _, rel_pos, rel_quat = self._held
        hand_pos, hand_quat = self.ik.grip_pose(self.executor.q)
        pos, quat = compose_pose(hand_pos, hand_quat, rel_pos, rel_quat)
        return np.concatenate([pos, quat])

    def _grasped_at(
        self, pose: npt.NDArray[np.float64], g: Grasp
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Where an object believed at ``pose`` sits in the hand once the fingers have closed on it:
        its grasp spot centred between the fingers (closing pushes it there), as it was along them."""
        grip_pos, grip_quat = self.ik.grip_pose(self.executor.q)
        close = np.array([-np.sin(g.hand_yaw), np.cos(g.hand_yaw), 0.0])
        spot = g.grip_site(pose[:3], quat_yaw(pose[3:]) + g.offset)
        pos = pose[:3] - float(np.dot(spot - grip_pos, close)) * close
        return relative_pose(grip_pos, grip_quat, pos, pose[3:])

    def perceive(self) -> npt.NDArray[np.float64]:
        """The believed poses; with :attr:`track_held`, the held object where the hand carries it."""
        poses = np.array(self._perceive(), dtype=np.float64)
        held = self.held_pose()
        if self.track_held and held is not None:
            poses[self.holding] = held
        return poses

    # ----------------------------------------------------------------- world
    def _world(self, poses: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Full qpos of the believed world: the robot's joints, objects at ``poses`` ((n, 7))."""
        sc, robot = self.scene, self.executor.robot
        q = sc.home_qpos.copy()
        q[sc.qpos_planning] = robot.joints()
        q[sc.qpos_fingers] = robot.fingers()
        for slot, pose in enumerate(poses):
            q[sc.slot_qpos[slot] : sc.slot_qpos[slot] + 7] = pose
        return q

    # -------------------------------------------------------------- execute
    def retract(self, q_home: npt.ArrayLike) -> PlanResult:
        """Take the empty hand back to ``q_home`` (torso + arm), out of the cameras' view."""
        report = MoveReport(-1, "", (0.0, 0.0, 0.0))
        self._go_empty(np.asarray(q_home, dtype=np.float64), report)
        return report.plans[-1]

    def _go_empty(self, q: npt.NDArray[np.float64], report: MoveReport) -> bool:
        """Take the empty hand to joints ``q`` (torso + arm) along a planned path."""
        self.checker.hold(None)
        self.checker.max_hand_tilt = None
        self.checker.sync(self._world(self.perceive()))
        self.checker.set_fingers(float(self.executor.robot.fingers().mean()))
        self.checker.ignore(())
        return self.motion.transit(q, self.config.speed, report)

    def _clear_view(self, report: MoveReport) -> None:
        """After a failed try, the empty hand to :attr:`look_from` (the try's reason stays the
        move's; a path not found leaves the hand where it is, and the next look sees what it can)."""
        assert self.look_from is not None
        reason, planning = report.reason, report.planning_failed
        if np.abs(self.executor.q - self.look_from).max() > 0.01:
            # Straight up first: what the try dropped or pushed lies under the hand, not where
            # the checks believe it, and a path planned from low down can sweep it away.
            pos, quat = self.ik.grip_pose(self.executor.q)
            self.motion.line(pos + [0, 0, self.config.lift], quat, report, min_fraction=0.0)
            self._go_empty(self.look_from, report)
        report.set_reason(reason, planning)

    def move(self, slot: int, target: tuple[float, float, float]) -> MoveReport:
        """Take the object in ``slot`` to ``target`` (x, y, yaw on the table)."""
        name = self.names[slot]
        report = MoveReport(slot, name, (float(target[0]), float(target[1]), float(target[2])))
        if slot in self._unseen and (sighting := self._sight(slot)) is not Sighting.SEEN:
            report.set_reason(sighting.value)
            return report
        poses = self.perceive()
        pose = poses[slot]
        yaw, tilt = math.degrees(quat_yaw(pose[3:])), math.degrees(quat_tilt(pose[3:]))
        report.start = (float(pose[0]), float(pose[1]), yaw, tilt)
        others = np.delete(poses[:, :2], slot, axis=0)
        if len(others):
            report.nearest = float(np.linalg.norm(others - pose[:2], axis=1).min())
        for _ in range(self.config.max_attempts):
            report.set_reason("")
            outcome = self._attempt(slot, name, poses, target, report)
            if outcome is Outcome.PLACED:
                report.placed = True
                self.poses.placed(slot)
                return report
            if report.executed and self.look_from is not None:
                self._clear_view(report)
            if outcome is Outcome.FATAL:
                return report
            # A missed or slipped grasp: look again (the object may have moved) and retry.
            if (sighting := self._sight(slot)) is not Sighting.SEEN:
                report.set_reason(f"{report.reason}; then {sighting.value}", report.planning_failed)
                return report
            poses = self.perceive()
        return report

    def _sight(self, slot: int) -> Sighting:
        """What :attr:`look_for` finds of the object in ``slot`` (seen, without it); one not seen
        standing is kept in :attr:`_unseen`."""
        if self.look_for is None:
            return Sighting.SEEN
        sighting = self.look_for(slot)
        (self._unseen.discard if sighting is Sighting.SEEN else self._unseen.add)(slot)
        return sighting

    def plan(self, slot: int, poses: npt.NDArray[np.float64], target: tuple[float, float, float]) -> MovePlan | str:
        """The grasp and poses the next try of moving ``slot`` to ``target`` would take, the objects
        believed at ``poses`` ((n, 7)), with no motion; or why there are none."""
        self.checker.hold(None)
        self.checker.max_hand_tilt = None
        self.checker.sync(self._world(poses))
        self.poses.last_blockers = set()
        return self.poses.candidate(slot, self.names[slot], poses[slot], target)

    def _attempt(
        self,
        slot: int,
        name: str,
        poses: npt.NDArray[np.float64],
        target: tuple[float, float, float],
        report: MoveReport,
    ) -> Outcome:
        """One try at a move: plan its poses, pick the object up, carry it and set it down."""
        plan = self.plan(slot, poses, target)
        report.refused.update(self.poses.refusals)
        if isinstance(plan, str):
            report.set_reason(plan)
            report.blocked_by = tuple(sorted(self.poses.last_blockers))
            return Outcome.FATAL
        report.executed = True
        self._closed_at, self._lift_elevation = -1, 90.0
        outcome = self._pick(slot, plan, poses, report)
        if outcome is None:
            outcome = self._carry_and_place(slot, name, plan, target, report)
        g = plan.grasp
        if outcome is Outcome.RETRY:  # missed or slipped: the next try closes across another side first
            self.poses.missed(slot, g)
        report.tries.append(
            GraspTry(
                math.degrees(g.hand_yaw),
                g.grip_height,
                g.width,
                self._closed_at,
                outcome,
                report.reason,
                self._lift_elevation,
            )
        )
        return outcome

    def _pick(self, slot: int, plan: MovePlan, poses: npt.NDArray[np.float64], report: MoveReport) -> Outcome | None:
        """Reach the pre-grasp, go down, close the fingers and lift: None when the object is held
        up in the hand, else the outcome of the try."""
        ex, cfg, g = self.executor, self.config, plan.grasp
        ex.set_fingers(g.opening, steps=0)
        self.checker.set_fingers(g.opening)
        self.checker.ignore(())
        if not self.motion.transit(plan.q_pre, cfg.speed, report):
            return Outcome.FATAL
        ex.set_fingers(g.opening, steps=4)
        quat = hand_quat(g.hand_yaw)
        grasp_pos, _ = self.ik.grip_pose(plan.q_grasp)
        if not self.motion.line(grasp_pos, quat, report):
            return Outcome.FATAL
        ex.set_fingers(0.0, steps=12)
        self._closed_at = ex.steps
        if ex.finger_gap < 0.5 * g.width:
            report.set_reason("grasp missed (fingers closed on nothing)")
            self.motion.line(grasp_pos + [0, 0, cfg.lift], quat, report)
            return Outcome.RETRY
        if cfg.grasp == "attach":
            self.executor.attach(slot)
        self._held = (slot, *self._grasped_at(poses[slot], g))
        # The held object travels with the hand in the collision checks, as it sits at the grasp.
        self._check_holding(slot, g, poses)
        lift = self.poses.lift_height(slot)
        lifted = False
        for elevation in LIFT_ELEVATIONS:
            end = grasp_pos + _lift_vector(grasp_pos, lift, elevation)
            # Straight up is clear of the neighbours; a leaning lift is checked first.
            lifted = self.motion.line(end, quat, report, min_fraction=min(1.0, cfg.lift / lift), checked=elevation < 90)
            if lifted:
                self._lift_elevation = elevation
                report.set_reason("")
                break
        return self._held_check(lifted, g, "lift", report)

    def _carry_and_place(
        self, slot: int, name: str, plan: MovePlan, target: tuple[float, float, float], report: MoveReport
    ) -> Outcome:
        """Carry the held object above its target, set it down and let go."""
        ex, cfg, g = self.executor, self.config, plan.grasp
        # Look at the object in the hand: where it really sits sets the place pose and the carry's checks.
        poses = self.perceive()
        replanned = self.poses.replan_place(slot, name, g, target, poses)
        if replanned is None:  # keep the planned poses: the object may land a little off
            replanned = (plan.q_place, plan.q_preplace, plan.place_quat)
        self._check_holding(slot, g, poses)
        other = partial(self.poses.replan_place, slot, name, g, target, poses, from_arm=False)
        carried = self._carry(replanned, other, report)
        failed = self._held_check(carried is not None, g, "transit", report)
        if failed is not None:
            return failed
        assert carried is not None
        q_place, q_preplace, place_quat = carried
        # Look again above the spot (the object can turn in the fingers while the wrist turns) and
        # correct the hand before setting the object down.
        poses = self.perceive()
        corrected = self.poses.replan_place(slot, name, g, target, poses)
        self._check_holding(slot, g, poses)
        if corrected is not None and np.abs(corrected[1] - ex.q).max() > 0.005:
            if self.motion.transit(corrected[1], cfg.carry_speed, report):
                q_place, q_preplace, place_quat = corrected
            else:
                report.set_reason("")
        place_pos, _ = self.ik.grip_pose(q_place)
        if not self.motion.line(place_pos, place_quat, report):
            return self._drop(report, Outcome.FATAL)
        self.executor.attach(None)
        ex.set_fingers(g.opening, steps=10)
        self._held = None
        self.checker.hold(None)
        self.checker.max_hand_tilt = None
        rise = object_info(name).height + cfg.approach + FINGERTIP_BELOW_GRIP - g.grip_height
        self.motion.line(place_pos + [0, 0, rise], place_quat, report)
        return Outcome.PLACED

    def _carry(
        self, planned: PlacePoses, other: Callable[[], PlacePoses | None], report: MoveReport
    ) -> PlacePoses | None:
        """Carry the held object to the pre-place pose of ``planned`` (place, pre-place, hand
        quaternion). Where no path is found, ``other`` gives the place poses solved again from the
        ready pose: another arm configuration of the same place pose (IK from the grasp can end with
        a roll joint at its limit, which few paths reach), planned to once. The poses carried to, or None."""
        if self.motion.transit(planned[1], self.config.carry_speed, report):
            return planned
        if not report.planning_failed:
            return None
        second = other()
        if second is None or np.abs(second[1] - planned[1]).max() < OTHER_GOAL_MIN_RAD:
            return None
        report.other_goals += 1
        if not self.motion.transit(second[1], self.config.carry_speed, report):
            return None
        report.set_reason("")
        return second

    def _held_check(self, moved: bool, g: Grasp, stage: str, report: MoveReport) -> Outcome | None:
        """After a motion while holding: None when it went and the object is still between the fingers,
        else drop it and return the outcome (fatal if the motion failed, retry after a slip)."""
        if not moved:
            return self._drop(report, Outcome.FATAL)
        if self.executor.finger_gap < 0.5 * g.width:
            report.set_reason(f"object slipped during the {stage}")
            return self._drop(report, Outcome.RETRY)
        return None

    def _check_holding(self, slot: int, g: Grasp, poses: npt.NDArray[np.float64]) -> None:
        """From now on the checks carry the object in ``slot`` where ``poses`` and the joints put it."""
        self.checker.sync(self._world(poses))
        self.checker.hold(slot)
        self.checker.set_fingers(g.width / 2)
        self.checker.ignore(())
        self.checker.max_hand_tilt = self.config.carry_tilt

    def _drop(self, report: MoveReport, outcome: Outcome) -> Outcome:
        """Let go of whatever is held (the object falls where it is)."""
        self.executor.attach(None)
        self.executor.set_fingers(C.FINGER_OPEN / 2, steps=8)
        self._held = None
        self.checker.hold(None)
        self.checker.max_hand_tilt = None
        return outcome
