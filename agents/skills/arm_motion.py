"""The arm's motions a skill strings together: planned transits of the joints (RRT-Connect, then
time-parameterized) and straight lines of the grip site (IK along the line), each checked against
the believed world."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from fetch_tidy import constants as C
from fetch_tidy.agents.skills.executor import ArmExecutor
from fetch_tidy.agents.skills.move_record import PLANNING_FAILED, MoveReport
from fetch_tidy.motion.collision import CollisionChecker
from fetch_tidy.motion.ik import ArmIK
from fetch_tidy.motion.planner import MotionPlanner
from fetch_tidy.motion.trajectory import time_parameterize
from fetch_tidy.scene.fetch_robot import ACCELERATION_LIMITS, VELOCITY_LIMITS

#: A checked straight path counts collisions once it has risen this far (metres): below, a lifted
#: object is still within the carry clearance of the table it stood on.
_CLEAR_OF_TABLE = 0.035


class ArmMotion:
    """Moves the arm of ``executor``: transits planned by ``planner`` and straight lines solved by
    ``ik``, checked by ``checker`` (set up by the skill for what it holds and avoids).

    Args:
        line_mps: top speed of the grip site along straight lines, m/s.
    """

    def __init__(
        self, executor: ArmExecutor, ik: ArmIK, checker: CollisionChecker, planner: MotionPlanner, line_mps: float
    ) -> None:
        self.executor, self.ik, self.checker, self.planner = executor, ik, checker, planner
        self.line_mps = line_mps
        self._vmax = np.array([VELOCITY_LIMITS[n] for n in C.PLANNING_JOINTS])
        self._amax = np.array([ACCELERATION_LIMITS[n] for n in C.PLANNING_JOINTS])

    def transit(self, q_goal: npt.NDArray[np.float64], speed: float, report: MoveReport) -> bool:
        """Plan a path of the joints to ``q_goal`` (torso + arm) and follow it at ``speed`` (a fraction
        of the joint limits), after rising clear of what the hand starts too close to; a path not
        found is the move's planning failure."""
        self.escape(report)
        result = self.planner.plan(self.executor.q, q_goal)
        report.plans.append(result)
        if not result.success:
            report.set_reason(f"{PLANNING_FAILED}: {result.reason}", planning=True)
            return False
        self.executor.follow(time_parameterize(result.path, self._vmax, self._amax, speed))
        return True

    def risen(self, q: npt.NDArray[np.float64], start: npt.NDArray[np.float64]) -> float:
        """How far ``q`` puts the grip site above ``start``, metres."""
        return float(self.ik.grip_pose(q)[0][2] - start[2])

    def escape(self, report: MoveReport) -> None:
        """Rise straight up (at most 15 cm) while the hand starts too close to something (e.g. after a drop)."""
        for _ in range(3):
            if self.checker.is_free(self.executor.q):
                return
            pos, quat = self.ik.grip_pose(self.executor.q)
            if not self.line(pos + [0, 0, 0.05], quat, report):
                return

    def line(
        self,
        end_pos: npt.ArrayLike,
        quat: npt.NDArray[np.float64],
        report: MoveReport,
        min_fraction: float = 1.0,
        checked: bool = False,
    ) -> bool:
        """Move the grip site straight to ``end_pos``; with ``min_fraction`` < 1, going part of the
        way (at least that fraction, e.g. a lift near the edge of the reach) is enough; with
        ``checked``, only when every waypoint is collision-free."""
        start, _ = self.ik.grip_pose(self.executor.q)
        path, ok = self.ik.line(self.executor.q, end_pos, quat)
        reached, _ = self.ik.grip_pose(path[-1])
        if not ok:
            total = float(np.linalg.norm(np.asarray(end_pos) - start))
            if total <= 0 or np.linalg.norm(reached - start) < min_fraction * total or len(path) < 2:
                report.set_reason("no IK solution along a straight approach")
                return False
        if checked and not all(self.checker.is_free(q) for q in path[1:] if self.risen(q, start) > _CLEAR_OF_TABLE):
            report.set_reason("the straight path is blocked")
            return False
        slowest = float(np.linalg.norm(reached - start)) / self.line_mps
        self.executor.follow(
            time_parameterize(path, self._vmax, self._amax, stop_at_waypoints=False, min_duration=slowest), 0.005
        )
        return True
