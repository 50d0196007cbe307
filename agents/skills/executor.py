"""Runs joint trajectories and gripper commands on a :class:`~fetch_tidy.agents.skills.robot.Robot`."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from fetch_tidy import constants as C
from fetch_tidy.agents.skills.robot import EpisodeTruncated, Robot
from fetch_tidy.motion.trajectory import Trajectory

__all__ = ["ArmExecutor", "EpisodeTruncated"]


class ArmExecutor:
    """Steps the robot with joint targets: the only way the skills move it.

    Reads only what the robot has: its joint positions and finger openings.

    Args:
        robot: the robot (e.g. :class:`~fetch_tidy.agents.skills.robot.SimRobot` on the env).
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.dt = robot.control_dt
        # A position actuator lags a moving setpoint by (kv + joint damping) / kp seconds at steady
        # speed; commanding each joint that far ahead keeps the arm on the planned path.
        self.lead = robot.arm.lag()
        self.gripper = 1.0  # command in [-1, 1]

    @property
    def steps(self) -> int:
        """Control steps taken so far."""
        return self.robot.steps

    @property
    def step_time(self) -> float:
        """Wall seconds spent inside the robot's steps (physics and control)."""
        return self.robot.step_time

    def attach(self, slot: int | None) -> None:
        """Weld the object in ``slot`` to the hand, or release it (None): the ``grasp="attach"``
        comparison mode only; physical grasping never calls it."""
        self.robot.attach(slot)

    @property
    def q(self) -> npt.NDArray[np.float64]:
        """Torso + arm joint positions (8,)."""
        return self.robot.joints()

    @property
    def finger_gap(self) -> float:
        """Distance between the finger pads, metres (the joints' sum)."""
        return float(self.robot.fingers().sum())

    def step(self, q_target: npt.ArrayLike) -> None:
        """One step toward ``q_target`` with the current gripper command."""
        self.robot.step(q_target, self.gripper)

    def follow(self, traj: Trajectory, settle_tol: float = 0.01, max_settle_steps: int = 25) -> None:
        """Track ``traj`` (each joint commanded :attr:`lead` seconds ahead), then wait until every
        joint is within ``settle_tol`` of its end."""
        n = int(np.ceil(traj.duration / self.dt))
        joints = np.arange(len(self.lead))
        for k in range(1, n + 1):
            t = k * self.dt
            self.step(np.array([traj.sample(t + lead)[j] for j, lead in zip(joints, self.lead, strict=True)]))
        self.hold(traj.waypoints[-1], settle_tol, max_settle_steps)

    def hold(self, q: npt.ArrayLike, tol: float = 0.01, max_steps: int = 25) -> None:
        """Keep commanding ``q`` until the arm is within ``tol`` of it (at most ``max_steps``)."""
        target = np.asarray(q, dtype=np.float64)
        for _ in range(max_steps):
            if np.abs(self.q - target).max() < tol:
                return
            self.step(target)

    def set_fingers(self, opening: float, steps: int = 12) -> None:
        """Command each finger to ``opening`` metres (0 closed) and wait ``steps`` env steps."""
        self.gripper = float(np.clip(2.0 * opening / C.FINGER_OPEN - 1.0, -1.0, 1.0))
        q = self.robot.commanded()
        for _ in range(steps):
            self.step(q)
