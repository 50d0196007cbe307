"""Runs joint trajectories and gripper commands through FetchTidy-v0's ``joint`` control mode."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from fetch_tidy import constants as C
from fetch_tidy.errors import ConfigError
from fetch_tidy.motion.trajectory import Trajectory

if TYPE_CHECKING:  # the type only: skills act through the env's step, never import its module
    from fetch_tidy.envs.fetch_tidy_env import FetchTidyEnv


class EpisodeTruncated(Exception):
    """The env truncated the episode (time limit or unstable physics) while a skill ran."""


class ArmExecutor:
    """Steps the env with joint targets: the only way the agents move the robot.

    Reads only what the robot has: its joint positions and finger openings.

    Args:
        env: the env (any wrapper around a :class:`FetchTidyEnv` in ``joint`` mode).
        on_step: called with the step's ``(obs, info)`` after every env step (videos, logging).
    """

    def __init__(self, env: Any, on_step: Callable[[dict[str, Any], dict[str, Any]], None] | None = None) -> None:
        self.env = env
        self.core: FetchTidyEnv = env.unwrapped
        if self.core.config.control != "joint":
            raise ConfigError(f"the agents drive control='joint'; this env has control={self.core.config.control!r}")
        self.on_step = on_step
        sc = self.core.scene
        self._qpos = sc.qpos_planning
        self._fingers = sc.qpos_fingers
        self.dt = self.core.config.control_dt
        m = self.core.model
        acts = sc.act_planning
        # A position actuator lags a moving setpoint by (kv + joint damping) / kp seconds at steady
        # speed; commanding each joint that far ahead keeps the arm on the planned path.
        kv = -m.actuator_biasprm[acts, 2] + m.dof_damping[sc.dof_planning]
        self.lead = kv / m.actuator_gainprm[acts, 0]
        self.gripper = 1.0  # command in [-1, 1]
        self.steps = 0
        self.step_time = 0.0  # wall seconds inside env.step
        self.last_obs: dict[str, Any] | None = None
        self.last_info: dict[str, Any] = {}

    def attach(self, slot: int | None) -> None:
        """Weld the object in ``slot`` to the hand, or release it (None): the ``grasp="attach"``
        comparison mode only; physical grasping never calls it."""
        self.core.attach(slot)

    @property
    def q(self) -> npt.NDArray[np.float64]:
        """Torso + arm joint positions (8,)."""
        return self.core.data.qpos[self._qpos].copy()

    @property
    def finger_gap(self) -> float:
        """Distance between the finger pads, metres (the joints' sum)."""
        return float(self.core.data.qpos[self._fingers].sum())

    def step(self, q_target: npt.ArrayLike) -> None:
        """One env step toward ``q_target`` with the current gripper command."""
        action = np.append(np.asarray(q_target, dtype=np.float64), self.gripper).astype(np.float32)
        t0 = time.perf_counter()
        obs, _, _, truncated, info = self.env.step(action)
        self.step_time += time.perf_counter() - t0
        self.steps += 1
        self.last_obs, self.last_info = obs, info
        if self.on_step is not None:
            self.on_step(obs, info)
        if truncated:
            raise EpisodeTruncated(info.get("unstable", "time limit"))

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
        q = self.core.data.ctrl[self.core.scene.act_planning].copy()
        for _ in range(steps):
            self.step(q)
