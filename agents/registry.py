"""The agents the benchmark, the CLI and the demo can run, by name: one registration each.

An agent is one file that defines an :class:`AgentEntry` (the settings of its own it
declares, how to make its settings from a :class:`~fetch_tidy.harness.benchmark.BenchmarkConfig`,
the agent from them, and a label), plus one line below, or an entry point of the group
``fetch_tidy.agents`` in another package (see :mod:`fetch_tidy.plugins`). The options an
agent declares become ``fetch-tidy benchmark`` / ``tidy`` flags and keys of a benchmark
config's ``options``: nothing else needs to know of them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from fetch_tidy import checks
from fetch_tidy.errors import ConfigError
from fetch_tidy.plugins import Registry


@dataclass(frozen=True)
class AgentOption:
    """A setting of one agent's own: the key ``name`` of a benchmark config's ``options`` and the
    CLI flag ``--name`` (underscores as dashes; a bool one is ``--name`` / ``--no-name``).

    Attributes:
        name: its key, a Python identifier.
        default: its value where none is given; its type (str, bool, int or float) is the option's.
        help: what it does, for ``--help``.
        choices: the values allowed (a str option), or a function giving them (read when asked,
            e.g. a registry's names); None: any value of its type.
    """

    name: str
    default: Any
    help: str
    choices: Sequence[str] | Callable[[], Sequence[str]] | None = None

    def allowed(self) -> tuple[str, ...] | None:
        """The values allowed, or None (any of its type)."""
        if self.choices is None:
            return None
        return tuple(self.choices() if callable(self.choices) else self.choices)

    def check(self, value: Any) -> Any:
        """``value`` as this option holds it; a value of another type, or not allowed, is a clear error."""
        label = f"option {self.name}"
        if isinstance(self.default, bool):
            return checks.boolean(label, value)
        if isinstance(self.default, int):
            return checks.integer(label, value)
        if isinstance(self.default, float):
            return checks.real(label, value)
        allowed = self.allowed()
        if allowed is not None:
            return checks.choice(label, value, allowed)
        if not isinstance(value, str):
            raise ConfigError(f"{label}={value!r}; need a string")
        return value


@dataclass(frozen=True)
class AgentEntry:
    """How to run one kind of agent.

    Attributes:
        settings: the agent's settings from a benchmark config (its fields grasp, planner, style, and
            its ``options``, each of ``options`` below, given or default); raises
            :class:`~fetch_tidy.errors.ConfigError` on bad ones.
        make: the agent from its settings and a seed; it implements :class:`~fetch_tidy.agents.base.Agent`.
        label: a short name of the variant a benchmark config asks for, e.g. ``imagined (rule, ...)``.
        options: the settings of its own it declares (:class:`AgentOption`).
    """

    settings: Callable[[Any], Any]
    make: Callable[[Any, int], Any]
    label: Callable[[Any], str]
    options: tuple[AgentOption, ...] = ()

    def resolve(self, agent: str, given: Mapping[str, Any]) -> dict[str, Any]:
        """Its options: the ``given`` ones checked, the others at their defaults (in declared order);
        an option it does not declare is a clear error naming the ones it does."""
        declared = {o.name: o for o in self.options}
        unknown = sorted(set(given) - set(declared))
        if unknown:
            known = ", ".join(declared) or "none"
            raise ConfigError(f"agent {agent!r} has no option {', '.join(map(repr, unknown))}; its options: {known}")
        return {name: o.check(given[name]) if name in given else o.default for name, o in declared.items()}


AGENTS: Registry[AgentEntry] = Registry("agent", group="fetch_tidy.agents", entry_type=AgentEntry)
AGENTS.register("oracle", "fetch_tidy.agents.oracle:ENTRY")
AGENTS.register("imagined", "fetch_tidy.agents.imagined:ENTRY")


def loop_settings(cfg: Any) -> Any:
    """The move loop's settings a benchmark config asks for (grasp mode, planner)."""
    from fetch_tidy.agents.skills.pick_place_config import PickPlaceConfig
    from fetch_tidy.agents.skills.tidy_loop import LoopConfig
    from fetch_tidy.motion.planner import PlannerConfig

    return LoopConfig(skill=PickPlaceConfig(grasp=cfg.grasp, planner=PlannerConfig(planner=cfg.planner)))
