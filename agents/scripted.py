"""A scripted agent that hovers the gripper over each object in turn (a motion demo, not a tidier)."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from fetch_tidy.envs.spaces import OBS_GRIP_POS, OBS_ROBOT_DIM


class HoverAgent:
    """Visits each object with the gripper at a safe height above the table, in ``ee`` control mode.

    Reads object positions from the state observation, like any scripted
    baseline, and never goes lower than ``hover_height`` above the table top,
    so it does not touch the objects; it does not grasp.

    Args:
        max_objects: the env's ``max_objects`` (object slots in the observation).
        table_height: z of the table top, metres.
        hover_height: gripper height above the table top, metres (above the tallest object).
        dwell_steps: steps to stay over each object.
    """

    def __init__(
        self, max_objects: int, table_height: float, hover_height: float = 0.35, dwell_steps: int = 10
    ) -> None:
        self.max_objects = max_objects
        self.safe_z = table_height + hover_height
        self.dwell_steps = dwell_steps
        self.reset()

    def reset(self) -> None:
        """Start again from the first object."""
        self._target = 0
        self._dwell = 0

    def act(self, obs: dict[str, Any]) -> npt.NDArray[np.float32]:
        """One ``ee`` action (dx, dy, dz, gripper) in [-1, 1]."""
        state = obs["observation"]
        grip = state[OBS_GRIP_POS]
        objs = state[OBS_ROBOT_DIM:].reshape(self.max_objects, 8)
        present = np.flatnonzero(objs[:, 7] > 0.5)
        if present.size == 0:
            return np.zeros(4, np.float32)
        slot = present[self._target % present.size]
        goal = np.array([objs[slot, 0], objs[slot, 1], self.safe_z])
        if grip[2] < self.safe_z - 0.03:  # climb first, then travel
            goal = np.array([grip[0], grip[1], self.safe_z])
        delta = goal - grip
        if np.linalg.norm(delta) < 0.02:
            self._dwell += 1
            if self._dwell >= self.dwell_steps:
                self._target += 1
                self._dwell = 0
        action = np.clip(delta / 0.05, -1.0, 1.0)
        return np.append(action, 1.0).astype(np.float32)
