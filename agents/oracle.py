"""OracleGoalAgent: tidies with the simulator's true goal and object poses, the upper bound for perception."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fetch_tidy.agents.base import EpisodeReport
from fetch_tidy.agents.privileged import GroundTruth
from fetch_tidy.agents.registry import AgentEntry, loop_settings
from fetch_tidy.agents.skills.executor import ArmExecutor
from fetch_tidy.agents.skills.pick_place import PickPlace
from fetch_tidy.agents.skills.robot import SimRobot
from fetch_tidy.agents.skills.tidy_loop import LoopConfig, run_moves
from fetch_tidy.motion.ik import ArmIK

#: The oracle's settings are the move loop's.
OracleConfig = LoopConfig


class OracleGoalAgent:
    """Reads the goal poses and object poses from the simulator, orders the moves, and picks and places.

    Alike objects trade goals first, so that each goes to the nearest goal of its class
    (:meth:`GroundTruth.nearest_goals`).

    It sees what no robot sees (true poses): an upper bound for the imagined-goal
    agent, which must get both from camera images. It acts only through the env's
    ``joint`` action space.

    Args:
        config: agent settings.
        seed: seed of its motion planner.
    """

    name = "oracle"

    def __init__(self, config: LoopConfig | None = None, seed: int = 0) -> None:
        self.config = config or LoopConfig()
        self.seed = seed
        self._ik: ArmIK | None = None  # built on the first episode, shared by the later ones

    def run_episode(
        self,
        env: Any,
        obs: dict[str, Any],
        on_step: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
    ) -> EpisodeReport:
        """Tidy the table of the episode ``env`` was just reset to."""
        truth = GroundTruth.of(env)
        robot = SimRobot(env, on_step)
        if self._ik is None:
            self._ik = ArmIK()
        skill = PickPlace(ArmExecutor(robot), truth.poses, truth.names, self.config.skill, self.seed, self._ik)
        report = EpisodeReport()
        home = robot.arm.home
        run_moves(skill, truth.names, truth.poses, truth.nearest_goals(), robot.config.table, self.config, home, report)
        return report


#: Its registration (:data:`fetch_tidy.agents.registry.AGENTS`): the move loop's settings from the benchmark's.
ENTRY = AgentEntry(
    settings=loop_settings, make=lambda config, seed: OracleGoalAgent(config, seed=seed), label=lambda cfg: "oracle"
)
