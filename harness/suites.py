"""Benchmark suites: named, disjoint sets of episode seeds, one to develop on and one to report on.

``dev`` is for development and failure analysis: look at its failures, choose fixes and
parameters on it. ``test`` is for reporting only: its results never choose a fix, a parameter
or a training length. Episode ``i`` of a suite runs on seed ``base_seed * 1000 + i``, so each
suite holds at most :data:`MAX_EPISODES` episodes and the two never share a seed (a test holds it).
"""

from __future__ import annotations

from dataclasses import dataclass

from fetch_tidy import checks

#: Episodes a suite holds (seeds ``base_seed * 1000`` to ``base_seed * 1000 + 999``).
MAX_EPISODES = 1000


@dataclass(frozen=True)
class Suite:
    """A named set of episode seeds.

    Attributes:
        name: ``dev`` or ``test``.
        base_seed: the benchmark's ``seed`` for it.
        purpose: what it may be used for.
    """

    name: str
    base_seed: int
    purpose: str

    def seeds(self, episodes: int) -> range:
        """Seeds of its first ``episodes`` episodes."""
        return range(self.base_seed * 1000, self.base_seed * 1000 + episodes)


#: The suites by name. ``dev`` holds seeds 0-999 (the seeds the motion stack was developed on
#: are among them); ``test`` seeds 5,171,000-5,171,999, never used before it was defined.
SUITES = {
    "dev": Suite("dev", 0, "development and failure analysis"),
    "test": Suite("test", 5171, "reporting only: never used to choose a fix, a parameter or a training length"),
}


def suite(name: str) -> Suite:
    """The suite ``name``; an unknown name is an error listing the suites."""
    checks.choice("suite", name, tuple(SUITES))
    return SUITES[name]
