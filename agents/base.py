"""The agent interface every fetch-tidy agent implements, and what an episode reports."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from fetch_tidy.agents.skills.move_record import MoveReport
from fetch_tidy.envs.config import FetchTidyConfig
from fetch_tidy.motion.planner import PlanResult

#: Simulated seconds an episode may take per object on the table (the agents' own move budget fits in it).
SIM_SECONDS_PER_OBJECT = 90.0


def episode_steps(n_objects: int, env_kwargs: dict[str, Any]) -> int:
    """``max_episode_steps`` for an episode of up to ``n_objects`` in the env ``env_kwargs`` makes
    (its control period from the env's own config)."""
    settings = {k: v for k, v in env_kwargs.items() if k not in ("render_mode", "max_episode_steps")}
    return int(SIM_SECONDS_PER_OBJECT / FetchTidyConfig.from_kwargs(**settings).control_dt) * n_objects


@dataclass(frozen=True)
class PerceptionRecord:
    """What an agent that perceives saw and aimed for at the start of an episode (JSON-able).

    Attributes:
        perceived_objects: the class of each object it read on the table.
        initial_poses: their (x, y, yaw), as it read them.
        goal_found: it found objects in its imagined goal.
        goal_count_consistent: the imagined goal held the objects it read on the table.
        goal_fixes: the repairs made to the imagined goal's objects.
        targets: the target (x, y, yaw) it chose for each object it read.
        objects_without_target: how many of them got no target (they stay).
        setup_s / perception_s / imagination_s: wall seconds of each step.
        count_fixes: how the objects the imaginer counted were held to the ones read on the table
            (objects counted in the image that the reading did not confirm, dropped; objects read
            that the counter missed, added).
    """

    perceived_objects: list[str]
    initial_poses: list[list[float]]
    goal_found: bool
    goal_count_consistent: bool
    goal_fixes: list[str]
    targets: list[list[float]]
    objects_without_target: int
    setup_s: float
    perception_s: float
    imagination_s: float
    count_fixes: list[str] = field(default_factory=list)


@dataclass
class EpisodeReport:
    """What an agent did in one episode.

    Attributes:
        moves: one report per pick-and-place, in order.
        steps: env steps taken.
        sim_time: simulated seconds.
        step_wall_time: wall seconds spent inside ``env.step`` (physics and control).
        other_plans: planning queries outside the moves (e.g. the final retract).
        truncated: the env truncated the episode (time limit or unstable physics).
        gave_up: why the agent stopped before every object was at its goal ("" otherwise).
        perception: what an agent that perceives saw and aimed for (None for the oracle).
    """

    moves: list[MoveReport] = field(default_factory=list)
    steps: int = 0
    sim_time: float = 0.0
    step_wall_time: float = 0.0
    other_plans: list[PlanResult] = field(default_factory=list)
    truncated: bool = False
    gave_up: str = ""
    perception: PerceptionRecord | None = None

    @property
    def plans(self) -> list[PlanResult]:
        """Every planning query of the episode, in order."""
        return [p for m in self.moves for p in m.plans] + self.other_plans


@runtime_checkable
class Agent(Protocol):
    """An agent that tidies the table of a FetchTidy-v0 episode.

    ``run_episode`` gets an env just reset (and the reset's observation) and acts
    until it is done; it returns an :class:`EpisodeReport`. The benchmark judges
    the final scene itself, from the simulator, whatever the agent reports.
    ``on_step`` is called after each env step with ``(obs, info)`` (videos, logs).
    """

    name: str

    def run_episode(self, env: Any, obs: dict[str, Any], on_step: Any = None) -> EpisodeReport:
        """Tidy the table of the episode ``env`` was just reset to."""
        ...
