"""Pick one object and place it at a target pose: IK, RRT-Connect transits, straight approaches, a friction grasp."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from fetch_tidy import constants as C
from fetch_tidy.agents.executor import ArmExecutor
from fetch_tidy.envs.fetch_tidy_env import READY_SEED
from fetch_tidy.errors import ConfigError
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
from fetch_tidy.motion.ik import ArmIK
from fetch_tidy.motion.planner import MotionPlanner, PlannerConfig, PlanResult
from fetch_tidy.motion.trajectory import time_parameterize
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.fetch_robot import ACCELERATION_LIMITS, VELOCITY_LIMITS

GRASP_MODES = ("physical", "attach")
#: Clearance (metres) checked at the grasp and place poses, where the fingers work close to
#: the table and neighbours (they get there on straight lines, not planned transits).
CONTACT_CLEARANCE = 0.002


@dataclass(frozen=True)
class PickPlaceConfig:
    """Settings of :class:`PickPlace`.

    Attributes:
        grasp: ``"physical"`` (friction only, the default) or ``"attach"`` (a weld while
            held, for comparison with the thesis's Gazebo set-up).
        max_attempts: grasp attempts per move (a missed or slipped grasp is retried).
        approach: fingertips start the descent this far above the object's top, metres.
        lift: the held object is lifted at least this far before the transit, and higher
            when needed to clear the tallest other object by 3 cm, metres.
        place_drop: the object is released this far above the table, metres.
        speed / line_speed / carry_speed: fractions of the joint limits for free transits,
            straight approaches, and transits while holding.
        clearance: distance kept from the table and objects while planning, metres.
        carry_clearance: distance kept between a held object and the world, metres.
        carry_tilt: largest tilt of the gripper from pointing down while holding, radians.
        planner: motion planner settings.
    """

    grasp: str = "physical"
    max_attempts: int = 3
    approach: float = 0.05
    lift: float = 0.10
    place_drop: float = 0.004
    speed: float = 1.0
    line_speed: float = 0.25
    carry_speed: float = 0.6
    clearance: float = 0.01
    carry_clearance: float = 0.025
    carry_tilt: float = 0.3
    planner: PlannerConfig = field(default_factory=PlannerConfig)

    def __post_init__(self) -> None:
        if self.grasp not in GRASP_MODES:
            raise ConfigError(f"grasp={self.grasp!r}; allowed: {', '.join(GRASP_MODES)}")
        if self.max_attempts < 1:
            raise ConfigError(f"max_attempts={self.max_attempts}; must be >= 1")
        for name in ("speed", "line_speed", "carry_speed"):
            v = getattr(self, name)
            if not 0 < v <= 1:
                raise ConfigError(f"{name}={v}; allowed: (0, 1]")


@dataclass
class MoveReport:
    """What happened when moving one object.

    Attributes:
        slot / name: the object.
        target: (x, y, yaw) it was taken to.
        placed: the skill released it at the target (the agent checks where it ended up).
        executed: the robot moved (False when no grasp or place pose was free, nothing was tried).
        blocked_by: when no grasp was free, the objects in the way.
        attempts: grasp attempts the robot made (1 when the first grasp held).
        plans: every planning query of the move.
        reason: why the move failed ("" when placed).
    """

    slot: int
    name: str
    target: tuple[float, float, float]
    placed: bool = False
    executed: bool = False
    blocked_by: tuple[int, ...] = ()
    attempts: int = 0
    plans: list[PlanResult] = field(default_factory=list)
    reason: str = ""


@dataclass(frozen=True)
class _MovePlan:
    grasp: Grasp
    q_pre: npt.NDArray[np.float64]
    q_grasp: npt.NDArray[np.float64]
    q_place: npt.NDArray[np.float64]
    q_preplace: npt.NDArray[np.float64]
    place_quat: npt.NDArray[np.float64]


class PickPlace:
    """Moves objects one at a time with the env's robot.

    The world it avoids is what the agent believes: object poses from ``perceive``
    (the simulator's truth for an oracle, camera estimates otherwise). The robot
    state comes from its joints.

    Args:
        executor: drives the env.
        perceive: returns the believed poses (n, 7) (x, y, z, qw, qx, qy, qz) of this episode's objects.
        config: skill settings.
        seed: seed of the motion planner.
    """

    def __init__(
        self,
        executor: ArmExecutor,
        perceive: Callable[[], npt.NDArray[np.float64]],
        config: PickPlaceConfig | None = None,
        seed: int = 0,
    ) -> None:
        self.executor = executor
        self.perceive = perceive
        self.config = config or PickPlaceConfig()
        self.core = executor.core
        self.scene = self.core.scene
        self.ik = ArmIK()
        self.checker = CollisionChecker(self.scene, self.config.clearance)
        self.checker.held_clearance = self.config.carry_clearance
        m = self.scene.model
        jids = m.actuator_trnid[self.scene.act_planning, 0]
        self.planner = MotionPlanner(
            self.checker, m.jnt_range[jids, 0], m.jnt_range[jids, 1], self.config.planner, seed
        )
        self._vmax = np.array([VELOCITY_LIMITS[n] for n in C.PLANNING_JOINTS])
        self._amax = np.array([ACCELERATION_LIMITS[n] for n in C.PLANNING_JOINTS])
        self.table = self.core.config.table
        #: Objects whose place made every grasp of the last impossible move collide (they could move away).
        self.last_blockers: set[int] = set()

    # ----------------------------------------------------------------- world
    def _world(self, poses: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Full qpos of the believed world: the robot's joints, objects at ``poses`` ((n, 7))."""
        sc, d = self.scene, self.core.data
        q = sc.home_qpos.copy()
        q[sc.qpos_planning] = d.qpos[sc.qpos_planning]
        q[sc.qpos_fingers] = d.qpos[sc.qpos_fingers]
        for slot, pose in enumerate(poses):
            q[sc.slot_qpos[slot] : sc.slot_qpos[slot] + 7] = pose
        return q

    def _free(
        self, q: npt.NDArray[np.float64], opening: float, ignore: tuple[int, ...], clearance: float | None = None
    ) -> bool:
        self.checker.set_fingers(opening)
        self.checker.ignore(ignore)
        return self.checker.is_free(q, clearance)

    def _seeds(self, x: float, y: float) -> list[npt.NDArray[np.float64]]:
        # The ready pose turned toward the spot first: solutions stay on the elbow-up branch, whose
        # configurations connect by short, easy paths; the current pose only as a last resort.
        aimed = READY_SEED.copy()
        aimed[1] = math.atan2(y, x)
        return [aimed, READY_SEED, self.executor.q]

    # ------------------------------------------------------------- planning
    def _lift_height(self, slot: int) -> float:
        """How far to lift the object in ``slot``: its bottom clears the tallest other object by 3 cm."""
        others = [object_info(n).height for i, n in enumerate(self.core.object_names) if i != slot]
        return max([self.config.lift, *(h + 0.03 for h in others)])

    def _candidate(
        self, slot: int, name: str, pose: npt.NDArray[np.float64], target: tuple[float, float, float]
    ) -> _MovePlan | str:
        """The best grasp + place pair with collision-free IK solutions, or why there is none.

        Pairs are tried deepest grasp first, then with the least turn of the hand between
        pick and place (the carry then needs the smallest wrist motion).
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
        pairs.sort(key=lambda p: (heights.index(p[0].grip_height), abs(wrap_angle(p[1] - p[0].hand_yaw))))
        rise = info.height + cfg.approach + FINGERTIP_BELOW_GRIP
        why = "no collision-free top-down grasp"
        blockers: set[int] = set()
        picks: dict[int, tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | None] = {}
        for g, yaw in pairs:
            key = id(g)
            if key not in picks:
                picks[key] = None
                quat = hand_quat(g.hand_yaw)
                grasp_pos = np.array([x, y, bottom + g.grip_height])
                r = self.ik.solve_seeds(grasp_pos, quat, self._seeds(x, y))
                if not r.converged:
                    why = "no IK solution for the grasp"
                    continue
                if not self._free(r.q, g.opening, (slot,), CONTACT_CLEARANCE):
                    blockers.update(self.checker.blocking_slots(r.q, CONTACT_CLEARANCE))
                    continue
                pre = self.ik.solve(grasp_pos + [0, 0, rise - g.grip_height], quat, r.q)
                if not pre.converged or not self._free(pre.q, g.opening, ()):
                    if pre.converged:
                        blockers.update(self.checker.blocking_slots(pre.q))
                    why = "pre-grasp pose unreachable or in collision"
                    continue
                picks[key] = (r.q, pre.q)
            pick = picks[key]
            if pick is None:
                continue
            q_grasp, q_pre = pick
            # As planned, the object sits centred between the fingers at the grasp height.
            placed = self._place(slot, g, (gx, gy), yaw, np.zeros(2), g.grip_height, q_grasp)
            if isinstance(placed, str):
                why = placed
                continue
            return _MovePlan(g, q_pre, q_grasp, *placed)
        self.last_blockers = (self.last_blockers | blockers) - {slot}
        return why

    def _place(
        self,
        slot: int,
        g: Grasp,
        goal_xy: tuple[float, float],
        hand_yaw: float,
        offset_xy: npt.NDArray[np.float64],
        height: float,
        seed: npt.NDArray[np.float64],
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]] | str:
        """Place and pre-place joint values and the hand quaternion that set the object down at ``goal_xy``.

        ``offset_xy`` is the object's position in the hand's frame (turning with the hand yaw)
        and ``height`` the grip site above the object's bottom, both as held.
        """
        c, s_ = math.cos(hand_yaw), math.sin(hand_yaw)
        shift = np.array([c * offset_xy[0] - s_ * offset_xy[1], s_ * offset_xy[0] + c * offset_xy[1]])
        place_pos = np.array(
            [goal_xy[0] - shift[0], goal_xy[1] - shift[1], self.table.height + height + self.config.place_drop]
        )
        pq = hand_quat(hand_yaw)
        place = self.ik.solve_seeds(place_pos, pq, [seed, *self._seeds(goal_xy[0], goal_xy[1])])
        if not place.converged:
            return "no IK solution for the place pose"
        if not self._free(place.q, g.opening, (slot,), CONTACT_CLEARANCE):
            self.last_blockers |= self.checker.blocking_slots(place.q, CONTACT_CLEARANCE)
            return "no collision-free place pose"
        for lift in (self._lift_height(slot), self.config.lift):  # as high as the carry goes, else the minimum
            preplace = self.ik.solve(place_pos + [0, 0, lift], pq, place.q)
            if preplace.converged and self._free(preplace.q, g.opening, (slot,)):
                return place.q, preplace.q, pq
            if preplace.converged:
                self.last_blockers |= self.checker.blocking_slots(preplace.q)
        return "the spot above the place pose is unreachable or taken"

    def _replan_place(
        self, slot: int, name: str, g: Grasp, target: tuple[float, float, float], poses: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]] | None:
        """The place poses for the object as it is actually held (it may turn or slide as the fingers close)."""
        held = poses[slot]
        grip, quat = self.ik.grip_pose(self.executor.q)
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
        for yaw in yaws:
            placed = self._place(slot, g, (target[0], target[1]), yaw, offset_xy, height, self.executor.q)
            if not isinstance(placed, str):
                return placed
        return None

    def _transit(self, q_goal: npt.NDArray[np.float64], speed: float, report: MoveReport) -> bool:
        self._escape(report)
        result = self.planner.plan(self.executor.q, q_goal)
        report.plans.append(result)
        if not result.success:
            report.reason = f"planning failed: {result.reason}"
            return False
        self.executor.follow(time_parameterize(result.path, self._vmax, self._amax, speed))
        return True

    def _escape(self, report: MoveReport) -> None:
        """Rise straight up (at most 15 cm) while the hand starts too close to something (e.g. after a drop)."""
        for _ in range(3):
            if self.checker.is_free(self.executor.q):
                return
            pos, quat = self.ik.grip_pose(self.executor.q)
            if not self._line(pos + [0, 0, 0.05], quat, report):
                return

    def _line(
        self, end_pos: npt.ArrayLike, quat: npt.NDArray[np.float64], report: MoveReport, min_fraction: float = 1.0
    ) -> bool:
        """Move the grip site straight to ``end_pos``; with ``min_fraction`` < 1, going part of the
        way (at least that fraction, e.g. a lift near the edge of the reach) is enough."""
        start, _ = self.ik.grip_pose(self.executor.q)
        path, ok = self.ik.line(self.executor.q, end_pos, quat)
        if not ok:
            reached, _ = self.ik.grip_pose(path[-1])
            total = float(np.linalg.norm(np.asarray(end_pos) - start))
            if total <= 0 or np.linalg.norm(reached - start) < min_fraction * total or len(path) < 2:
                report.reason = "no IK solution along a straight approach"
                return False
        self.executor.follow(
            time_parameterize(path, self._vmax, self._amax, self.config.line_speed, stop_at_waypoints=False), 0.005
        )
        return True

    # -------------------------------------------------------------- execute
    def retract(self, q_home: npt.ArrayLike) -> PlanResult:
        """Take the empty hand back to ``q_home`` (torso + arm), out of the cameras' view."""
        self.checker.hold(None)
        self.checker.max_hand_tilt = None
        self.checker.sync(self._world(self.perceive()))
        self.checker.set_fingers(float(self.core.data.qpos[self.scene.qpos_fingers].mean()))
        self.checker.ignore(())
        report = MoveReport(-1, "", (0.0, 0.0, 0.0))
        self._transit(np.asarray(q_home, dtype=np.float64), self.config.speed, report)
        return report.plans[-1]

    def move(self, slot: int, target: tuple[float, float, float]) -> MoveReport:
        """Take the object in ``slot`` to ``target`` (x, y, yaw on the table)."""
        name = self.core.object_names[slot]
        poses = self.perceive()
        report = MoveReport(slot, name, tuple(float(v) for v in target))  # type: ignore[arg-type]
        for _ in range(self.config.max_attempts):
            report.reason = ""
            outcome = self._attempt(slot, name, poses, target, report)
            if outcome == "placed":
                report.placed = True
                return report
            if outcome == "fatal":
                return report
            # A missed or slipped grasp: look again (the object may have moved) and retry.
            poses = self.perceive()
        return report

    def _attempt(
        self,
        slot: int,
        name: str,
        poses: npt.NDArray[np.float64],
        target: tuple[float, float, float],
        report: MoveReport,
    ) -> str:
        ex, cfg = self.executor, self.config
        self.checker.hold(None)
        self.checker.max_hand_tilt = None
        self.checker.sync(self._world(poses))
        self.last_blockers = set()
        plan = self._candidate(slot, name, poses[slot], target)
        if isinstance(plan, str):
            report.reason = plan
            report.blocked_by = tuple(sorted(self.last_blockers))
            return "fatal"
        g = plan.grasp
        report.executed = True
        report.attempts += 1
        ex.set_fingers(g.opening, steps=0)
        self.checker.set_fingers(g.opening)
        self.checker.ignore(())
        if not self._transit(plan.q_pre, cfg.speed, report):
            return "fatal"
        ex.set_fingers(g.opening, steps=4)
        quat = hand_quat(g.hand_yaw)
        grasp_pos, _ = self.ik.grip_pose(plan.q_grasp)
        if not self._line(grasp_pos, quat, report):
            return "fatal"
        ex.set_fingers(0.0, steps=12)
        if ex.finger_gap < 0.5 * g.width:
            report.reason = "grasp missed (fingers closed on nothing)"
            self._line(grasp_pos + [0, 0, cfg.lift], quat, report)
            return "retry"
        if cfg.grasp == "attach":
            self.core.attach(slot)
        # The held object travels with the hand in the collision checks, as it sits at the grasp.
        self._check_holding(slot, g, poses)
        lift = self._lift_height(slot)
        lifted = self._line(grasp_pos + [0, 0, lift], quat, report, min_fraction=min(1.0, cfg.lift / lift))
        failed = self._held_check(lifted, g, "lift", report)
        if failed:
            return failed
        # Look at the object in the hand: where it really sits sets the place pose and the carry's checks.
        poses = self.perceive()
        replanned = self._replan_place(slot, name, g, target, poses)
        if replanned is None:  # keep the planned poses: the object may land a little off
            replanned = (plan.q_place, plan.q_preplace, plan.place_quat)
        q_place, q_preplace, place_quat = replanned
        self._check_holding(slot, g, poses)
        failed = self._held_check(self._transit(q_preplace, cfg.carry_speed, report), g, "transit", report)
        if failed:
            return failed
        # Look again above the spot (the object can turn in the fingers while the wrist turns) and
        # correct the hand before setting the object down.
        poses = self.perceive()
        corrected = self._replan_place(slot, name, g, target, poses)
        self._check_holding(slot, g, poses)
        if corrected is not None and np.abs(corrected[1] - ex.q).max() > 0.005:
            if self._transit(corrected[1], cfg.line_speed, report):
                q_place, q_preplace, place_quat = corrected
            else:
                report.reason = ""
        place_pos, _ = self.ik.grip_pose(q_place)
        if not self._line(place_pos, place_quat, report):
            return self._drop(report, "fatal")
        self.core.attach(None)
        ex.set_fingers(g.opening, steps=10)
        self.checker.hold(None)
        self.checker.max_hand_tilt = None
        rise = object_info(name).height + cfg.approach + FINGERTIP_BELOW_GRIP - g.grip_height
        self._line(place_pos + [0, 0, rise], place_quat, report)
        return "placed"

    def _held_check(self, moved: bool, g: Grasp, stage: str, report: MoveReport) -> str:
        """After a motion while holding: "" when it went and the object is still between the fingers,
        else drop it and return the outcome ("fatal" if the motion failed, "retry" after a slip)."""
        if not moved:
            return self._drop(report, "fatal")
        if self.executor.finger_gap < 0.5 * g.width:
            report.reason = f"object slipped during the {stage}"
            return self._drop(report, "retry")
        return ""

    def _check_holding(self, slot: int, g: Grasp, poses: npt.NDArray[np.float64]) -> None:
        """From now on the checks carry the object in ``slot`` where ``poses`` and the joints put it."""
        self.checker.sync(self._world(poses))
        self.checker.hold(slot)
        self.checker.set_fingers(g.width / 2)
        self.checker.ignore(())
        self.checker.max_hand_tilt = self.config.carry_tilt

    def _drop(self, report: MoveReport, outcome: str) -> str:
        """Let go of whatever is held (the object falls where it is)."""
        self.core.attach(None)
        self.executor.set_fingers(C.FINGER_OPEN / 2, steps=8)
        self.checker.hold(None)
        self.checker.max_hand_tilt = None
        return outcome
