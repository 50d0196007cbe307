"""The robot as the skills see it: joint commands, joint state, cameras and the gripper.

:class:`Robot` is the interface; :class:`SimRobot` implements it on FetchTidy-v0's ``joint``
control mode, and is the only place outside the harness and the oracle's door
(:mod:`fetch_tidy.agents.privileged`) that touches the env's internals. Another robot (a real
Fetch, another simulator) implements the same few members.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from fetch_tidy.errors import ConfigError
from fetch_tidy.perception.camera import Camera
from fetch_tidy.scene.builder import Scene

StepHook = Callable[[dict[str, Any], dict[str, Any]], None]


class EpisodeTruncated(Exception):
    """The env truncated the episode (time limit or unstable physics) while a skill ran."""


class Robot(Protocol):
    """What a skill may use of the robot.

    Attributes:
        scene: the robot's model of itself and its workspace (kinematics, actuators, cameras, the
            table, the object models it knows), for IK and collision checks; never its state.
        config: the workspace's settings (table, object set, control period), never its state.
        control_dt: seconds per :meth:`step`.
        steps: steps taken so far; step_time: wall seconds spent in them.
    """

    scene: Scene
    config: Any
    control_dt: float
    steps: int
    step_time: float

    def joints(self) -> npt.NDArray[np.float64]:
        """Torso + arm joint positions (8,)."""
        ...

    def fingers(self) -> npt.NDArray[np.float64]:
        """The two finger joints' positions, metres."""
        ...

    def commanded(self) -> npt.NDArray[np.float64]:
        """The torso + arm joint targets being commanded now (8,)."""
        ...

    def step(self, q_target: npt.ArrayLike, gripper: float) -> None:
        """One control step toward ``q_target`` with gripper command ``gripper`` in [-1, 1] (-1
        closed); raises :class:`EpisodeTruncated` when the episode ends under it."""
        ...

    def images(self, camera: str, width: int, height: int, kinds: Sequence[str]) -> dict[str, Any]:
        """Images of ``camera`` (``rgb``, ``depth``, ``segmentation``) at ``width`` x ``height``."""
        ...

    def camera(self, camera: str, width: int, height: int) -> Camera:
        """The calibrated camera ``camera`` (intrinsics and pose) at ``width`` x ``height``."""
        ...

    def attach(self, slot: int | None) -> None:
        """Weld the object in ``slot`` to the hand, or release it (None): the ``grasp="attach"``
        comparison mode only; physical grasping never calls it."""
        ...


class SimRobot:
    """:class:`Robot` on a FetchTidy-v0 env in ``joint`` control mode.

    Args:
        env: the env (any wrapper around a ``FetchTidyEnv``).
        on_step: called with the step's ``(obs, info)`` after every env step (videos, logging).
    """

    def __init__(self, env: Any, on_step: StepHook | None = None) -> None:
        self.env = env
        self._core = env.unwrapped
        self.config = self._core.config
        if self.config.control != "joint":
            raise ConfigError(f"the agents drive control='joint'; this env has control={self.config.control!r}")
        self.scene: Scene = self._core.scene
        self.control_dt: float = self.config.control_dt
        self.on_step = on_step
        self.steps = 0
        self.step_time = 0.0

    def joints(self) -> npt.NDArray[np.float64]:
        return self._core.data.qpos[self.scene.qpos_planning].copy()

    def fingers(self) -> npt.NDArray[np.float64]:
        return self._core.data.qpos[self.scene.qpos_fingers].copy()

    def commanded(self) -> npt.NDArray[np.float64]:
        return self._core.data.ctrl[self.scene.act_planning].copy()

    def step(self, q_target: npt.ArrayLike, gripper: float) -> None:
        action = np.append(np.asarray(q_target, dtype=np.float64), gripper).astype(np.float32)
        t0 = time.perf_counter()
        obs, _, _, truncated, info = self.env.step(action)
        self.step_time += time.perf_counter() - t0
        self.steps += 1
        if self.on_step is not None:
            self.on_step(obs, info)
        if truncated:
            raise EpisodeTruncated(info.get("unstable", "time limit"))

    def images(self, camera: str, width: int, height: int, kinds: Sequence[str]) -> dict[str, Any]:
        result: dict[str, Any] = self._core.render_images(camera, width, height, tuple(kinds))
        return result

    def camera(self, camera: str, width: int, height: int) -> Camera:
        cam_id = self.scene.camera_ids[camera]
        return Camera.of(self._core.model, self._core.data, cam_id, width, height)

    def attach(self, slot: int | None) -> None:
        self._core.attach(slot)
