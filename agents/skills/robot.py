"""The robot as the skills see it: joint commands, joint state, cameras, the gripper, and the facts of its arm.

:class:`Robot` is the interface; :class:`SimRobot` implements it on FetchTidy-v0's ``joint``
control mode, and is, with the oracle's door (:mod:`fetch_tidy.agents.privileged`), the only
place that touches the env's internals. Another robot (a real Fetch, another simulator)
implements the same few members: its state and commands, its arm's limits and gains as plain
values (:class:`ArmFacts`), and its own model of itself and its workspace (loaded, as a real
robot loads its MJCF, never the simulator's live model).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from fetch_tidy.errors import ConfigError
from fetch_tidy.perception.camera import Camera
from fetch_tidy.scene.builder import Scene

StepHook = Callable[[dict[str, Any], dict[str, Any]], None]


class EpisodeTruncated(Exception):
    """The env truncated the episode (time limit or unstable physics) while a skill ran."""


class ArmFacts(NamedTuple):
    """The torso + arm joints (``fetch_tidy.constants.PLANNING_JOINTS`` order) as the skills need
    them; each array is (8,).

    Attributes:
        lower / upper: joint limits (metres for the torso lift, radians for the arm).
        kp: position gain of each joint's actuator (force per unit of position error).
        kv: velocity gain of each joint's actuator (its damping of the joint's speed).
        damping: the joint's own passive damping.
        home: the joint positions the robot tucks its arm to (out of its cameras' way).
    """

    lower: npt.NDArray[np.float64]
    upper: npt.NDArray[np.float64]
    kp: npt.NDArray[np.float64]
    kv: npt.NDArray[np.float64]
    damping: npt.NDArray[np.float64]
    home: npt.NDArray[np.float64]

    def lag(self) -> npt.NDArray[np.float64]:
        """Seconds each joint's position actuator lags a setpoint moving at a steady speed:
        (kv + damping) / kp."""
        return (self.kv + self.damping) / self.kp

    @classmethod
    def of(cls, scene: Scene) -> ArmFacts:
        """The facts of the torso + arm joints of a scene's model (its position actuators)."""
        m, acts = scene.model, scene.act_planning
        joints = m.actuator_trnid[acts, 0]
        return cls(
            lower=m.jnt_range[joints, 0].copy(),
            upper=m.jnt_range[joints, 1].copy(),
            kp=m.actuator_gainprm[acts, 0].copy(),
            kv=-m.actuator_biasprm[acts, 2],
            damping=m.dof_damping[scene.dof_planning].copy(),
            home=scene.home_qpos[scene.qpos_planning].copy(),
        )


class Robot(Protocol):
    """What a skill may use of the robot.

    Attributes:
        workspace: the robot's own model of itself and its workspace (kinematics, cameras, the table,
            the object models it knows, every object slot empty), for IK and collision checks: a
            model of its own, never the simulator's live one, and never its state.
        arm: the torso + arm joints' limits, gains and tuck pose, as plain values.
        config: the workspace's settings (table, object set, control period), never its state.
        control_dt: seconds per :meth:`step`.
        steps: steps taken so far; step_time: wall seconds spent in them.
    """

    workspace: Scene
    arm: ArmFacts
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
        """Weld the object in ``slot`` to the hand, or release it (None): welding is the
        ``grasp="attach"`` comparison mode only; physical grasping only ever releases."""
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
        self._scene: Scene = self._core.scene  # the simulator's own: addresses into its state
        # The robot's own model: a copy with no object in it, as a real robot loads its MJCF.
        self.workspace: Scene = self._scene.believed([])
        self.arm = ArmFacts.of(self.workspace)
        self.control_dt: float = self.config.control_dt
        self.on_step = on_step
        self.steps = 0
        self.step_time = 0.0

    def joints(self) -> npt.NDArray[np.float64]:
        return self._core.data.qpos[self._scene.qpos_planning].copy()

    def fingers(self) -> npt.NDArray[np.float64]:
        return self._core.data.qpos[self._scene.qpos_fingers].copy()

    def commanded(self) -> npt.NDArray[np.float64]:
        return self._core.data.ctrl[self._scene.act_planning].copy()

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
        cam_id = self._scene.camera_ids[camera]
        return Camera.of(self._core.model, self._core.data, cam_id, width, height)

    def attach(self, slot: int | None) -> None:
        self._core.attach(slot)
