"""A scripted agent that hovers the gripper over each object in turn (a motion demo, not a tidier)."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt


class HoverAgent:
    """Visits each object with the gripper, 12 cm above it, in ``ee`` control mode.

    Reads object positions from the state observation, like any scripted
    baseline; it never grasps.
    """

    def __init__(self, max_objects: int, dwell_steps: int = 12) -> None:
        self.max_objects = max_objects
        self.dwell_steps = dwell_steps
        self._target = 0
        self._dwell = 0

    def reset(self) -> None:
        """Start again from the first object."""
        self._target = 0
        self._dwell = 0

    def act(self, obs: dict[str, Any]) -> npt.NDArray[np.float32]:
        """One ``ee`` action (dx, dy, dz, gripper) in [-1, 1]."""
        state = obs["observation"]
        grip = state[18:21]
        objs = state[21:].reshape(self.max_objects, 8)
        present = np.flatnonzero(objs[:, 7] > 0.5)
        if present.size == 0:
            return np.zeros(4, np.float32)
        slot = present[self._target % present.size]
        goal = objs[slot, :3] + np.array([0.0, 0.0, 0.22])
        delta = goal - grip
        if np.linalg.norm(delta) < 0.02:
            self._dwell += 1
            if self._dwell >= self.dwell_steps:
                self._target += 1
                self._dwell = 0
        action = np.clip(delta / 0.05, -1.0, 1.0)
        return np.append(action, 1.0).astype(np.float32)
