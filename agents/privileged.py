"""The one privileged door: the simulator's truth about an episode, for those told to use it.

The oracle agent reads its object and goal poses here, and so does the imagined agent's
``initial_poses="simulator"`` variant (object classes and poses); the harness and the command
line read here what they judge and show. Nothing else reads the simulator's state (the robot's
simulator-side implementation, :class:`~fetch_tidy.agents.skills.robot.SimRobot`, drives it);
a layering test holds it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from fetch_tidy.judges.arrangement import class_assignment
from fetch_tidy.scene.builder import Scene

Pose2 = tuple[float, float, float]


@dataclass(frozen=True)
class GroundTruth:
    """What the simulator knows of the episode an env was just reset to.

    Attributes:
        names: the class of each object slot.
        poses: returns the objects' current poses (n, 7) (x, y, z, qw, qx, qy, qz).
        goals: the canonical goal (x, y, yaw) of each slot.
        scene: the env's own scene, its slots holding the true classes (``grasp="attach"`` welds them).
        config: the env's settings (its table, control period, goal threshold).
    """

    names: list[str]
    poses: Callable[[], npt.NDArray[np.float64]]
    goals: list[Pose2]
    scene: Scene
    config: Any

    @classmethod
    def of(cls, env: Any) -> GroundTruth:
        """The truth of ``env`` (any wrapper around a ``FetchTidyEnv``)."""
        core = env.unwrapped
        goals = [(float(g[0]), float(g[1]), float(g[2])) for g in np.asarray(core.goal_poses)]
        return cls(list(core.object_names), core.object_poses, goals, core.scene, core.config)

    def nearest_goals(self) -> list[Pose2]:
        """The goals with alike objects' goals traded so that each class's summed distance from
        where its objects stand now is least: alike objects are interchangeable (the judge's rule),
        and the imagined agent assigns its targets the same way."""
        flat = np.asarray(self.poses(), dtype=np.float64)[:, :2]
        order = class_assignment(self.names, flat, np.asarray(self.goals)[:, :2])
        return [self.goals[int(k)] for k in order]
