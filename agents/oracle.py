"""OracleGoalAgent: tidies with the simulator's true goal and object poses, the upper bound for perception."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from fetch_tidy.agents.base import EpisodeReport
from fetch_tidy.agents.executor import ArmExecutor, EpisodeTruncated
from fetch_tidy.agents.pick_place import PickPlace, PickPlaceConfig
from fetch_tidy.errors import ConfigError, SceneError
from fetch_tidy.geometry import quat_yaw
from fetch_tidy.motion.ik import ArmIK
from fetch_tidy.motion.ordering import Move, at_goal, buffer_spot, next_move
from fetch_tidy.scene.table import Table

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class OracleConfig:
    """Settings of :class:`OracleGoalAgent`.

    Attributes:
        skill: pick-and-place settings (``skill.grasp`` picks physical or attach grasping).
        max_moves_per_object: moves allowed per object (buffer moves and re-placements included).
        clearance: free space the task ordering keeps around footprints, metres.
        retract: finish with the arm back in its tuck, out of the head camera's view.
    """

    skill: PickPlaceConfig = field(default_factory=PickPlaceConfig)
    max_moves_per_object: int = 4
    clearance: float = 0.015
    retract: bool = True

    def __post_init__(self) -> None:
        if self.max_moves_per_object < 1:
            raise ConfigError(f"max_moves_per_object={self.max_moves_per_object}; must be >= 1")


class OracleGoalAgent:
    """Reads the goal poses and object poses from the simulator, orders the moves, and picks and places.

    It sees what no robot sees (true poses): an upper bound for the imagined-goal
    agent, which must get both from camera images. It acts only through the env's
    ``joint`` action space.

    Args:
        config: agent settings.
        seed: seed of its motion planner.
    """

    name = "oracle"

    def __init__(self, config: OracleConfig | None = None, seed: int = 0) -> None:
        self.config = config or OracleConfig()
        self.seed = seed
        self._ik: ArmIK | None = None  # built on the first episode, shared by the later ones

    def run_episode(
        self,
        env: Any,
        obs: dict[str, Any],
        on_step: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
    ) -> EpisodeReport:
        """Tidy the table of the episode ``env`` was just reset to."""
        core = env.unwrapped
        executor = ArmExecutor(env, on_step)
        if self._ik is None:
            self._ik = ArmIK()
        skill = PickPlace(executor, core.object_poses, self.config.skill, self.seed, self._ik)
        names = list(core.object_names)
        goals = [(float(g[0]), float(g[1]), float(g[2])) for g in core.goal_poses]
        report = EpisodeReport()
        moves = np.zeros(len(names), int)
        given_up = np.zeros(len(names), bool)
        # Objects the skill could not even start on (no free grasp or place pose now, e.g. a
        # neighbour in the fingers' way): set aside until some other object has moved.
        waiting = np.zeros(len(names), bool)
        blocked: set[int] = set()  # objects in the way of the waiting ones
        retry: list[int] = []  # waiting objects to try again right after a blocker was moved away
        try:
            while True:
                poses = core.object_poses()
                flat = [_on_table(p) for p in poses]
                move: Move | None = None
                while retry and move is None:
                    k = retry.pop(0)
                    if not at_goal(names[k], flat[k], goals[k]):
                        move = Move(k, goals[k], False)
                stuck = ""
                if move is None:
                    done = (given_up | waiting).tolist()
                    try:
                        move = next_move(names, flat, goals, core.config.table, self.config.clearance, done)
                    except SceneError as exc:
                        stuck = str(exc)
                if move is None and waiting.any():
                    # Stuck: a grasp is blocked by objects that will not move by themselves (e.g. already
                    # at their goal). Take one of them to a buffer spot, then retry the blocked ones.
                    move = self._clear_way(names, flat, goals, core.config.table, blocked, given_up)
                    if move is not None:
                        blocked.discard(move.index)
                        retry = [int(k) for k in np.flatnonzero(waiting)]
                if move is None:
                    if waiting.any():
                        report.gave_up = f"no grasp or place pose free for {int(waiting.sum())} object(s)"
                    report.gave_up = stuck or report.gave_up
                    break
                result = skill.move(move.index, move.target)
                report.moves.append(result)
                if not result.placed:
                    log.info("move of %s failed: %s", result.name, result.reason)
                if not result.placed and not result.executed:
                    waiting[move.index] = True
                    blocked.update(result.blocked_by)
                    continue
                if not move.to_buffer or not retry:
                    waiting[:] = False
                    blocked.clear()
                moves[move.index] += 1
                if moves[move.index] >= self.config.max_moves_per_object:
                    k = move.index
                    given_up[k] = not at_goal(names[k], _on_table(core.object_poses()[k]), goals[k])
            if self.config.retract:
                report.other_plans.append(skill.retract(core.scene.home_qpos[core.scene.qpos_planning]))
        except EpisodeTruncated as exc:
            report.truncated = True
            report.gave_up = f"episode truncated: {exc}"
        if given_up.any() and not report.gave_up:
            report.gave_up = (
                f"gave up on {int(given_up.sum())} object(s) after {self.config.max_moves_per_object} moves"
            )
        report.steps = executor.steps
        report.sim_time = executor.steps * executor.dt
        report.step_wall_time = executor.step_time
        return report

    def _clear_way(
        self,
        names: list[str],
        flat: list[tuple[float, float, float]],
        goals: list[tuple[float, float, float]],
        table: Table,
        blocked: set[int],
        given_up: npt.NDArray[np.bool_],
    ) -> Move | None:
        """A move of one object in the way of a blocked grasp to a buffer spot (None if none can go)."""
        for j in sorted(blocked):
            if given_up[j]:
                continue
            spot = buffer_spot(j, names, flat, goals, table, self.config.clearance)
            if spot is not None:
                return Move(j, spot, True)
        return None


def _on_table(pose: npt.NDArray[np.float64]) -> tuple[float, float, float]:
    """(x, y, yaw) of an upright object from its pose (x, y, z, qw, qx, qy, qz)."""
    return float(pose[0]), float(pose[1]), quat_yaw(pose[3:])
