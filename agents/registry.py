"""The agents the benchmark, the CLI and the demo can run, by name: one registration each.

An agent is one file that defines an :class:`AgentEntry` (how to make its settings
from a :class:`~fetch_tidy.harness.benchmark.BenchmarkConfig`, the agent from
them, and a label), plus one line below, or an entry point of the group
``fetch_tidy.agents`` in another package (see :mod:`fetch_tidy.plugins`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from fetch_tidy.errors import ConfigError
from fetch_tidy.plugins import Registry


@dataclass(frozen=True)
class AgentEntry:
    """How to run one kind of agent.

    Attributes:
        settings: the agent's settings from a benchmark config (its fields grasp, planner, style,
            imaginer, ...); raises :class:`~fetch_tidy.errors.ConfigError` on bad ones.
        make: the agent from its settings and a seed; it implements :class:`~fetch_tidy.agents.base.Agent`.
        label: a short name of the variant a benchmark config asks for, e.g. ``imagined (rule, ...)``.
    """

    settings: Callable[[Any], Any]
    make: Callable[[Any, int], Any]
    label: Callable[[Any], str]


def _check(entry: object) -> None:
    if not isinstance(entry, AgentEntry):
        raise ConfigError(f"an agent registration must be an AgentEntry, not {type(entry).__name__}")


AGENTS: Registry[AgentEntry] = Registry("agent", group="fetch_tidy.agents", check=_check)
AGENTS.register("oracle", "fetch_tidy.agents.oracle:ENTRY")
AGENTS.register("imagined", "fetch_tidy.agents.imagined:ENTRY")


def loop_settings(cfg: Any) -> Any:
    """The move loop's settings a benchmark config asks for (grasp mode, planner)."""
    from fetch_tidy.agents.skills.pick_place import PickPlaceConfig
    from fetch_tidy.agents.skills.tidy_loop import LoopConfig
    from fetch_tidy.motion.planner import PlannerConfig

    return LoopConfig(skill=PickPlaceConfig(grasp=cfg.grasp, planner=PlannerConfig(planner=cfg.planner)))
