"""The judges of a finished episode, read from the simulator's truth: at its goals, tidy, tidy near where it stood.

``truth`` is what the simulator knows of the episode (its object ``names``, ``poses()`` (n, 7),
canonical ``goals`` (n, 3) and ``config``): :class:`fetch_tidy.agents.privileged.GroundTruth`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from fetch_tidy.judges.arrangement import Verdict, judge_arrangement
from fetch_tidy.judges.carry import carry, judge_carry
from fetch_tidy.judges.tidiness import TidyVerdict, judge_tidiness
from fetch_tidy.scene.tidy import reads_scene


def judge_final(truth: Any) -> tuple[list[str], npt.NDArray[np.float64], Verdict, TidyVerdict]:
    """The episode's objects, their final poses, and both judges' verdicts."""
    names = list(truth.names)
    final = np.asarray(truth.poses())
    table = truth.config.table
    return names, final, judge_arrangement(names, final, truth.goals, table), judge_tidiness(names, final, table)


def judge_near(style: str, names: list[str], initial: Any, final: Any, truth: Any) -> dict[str, Any]:
    """The carry judge's record of an episode (:mod:`fetch_tidy.judges.carry`): the carry of the final table
    and of the canonical layout for every style; whether the table is tidy near where it stood (and
    why not) for a style whose layout reads the scene, None for the others."""
    if not reads_scene(style):  # the carries only: the verdict's tidiness check would go unused
        moved, canonical = carry(names, initial, final), carry(names, initial, truth.goals)
        return {"carry_m": round(moved, 4), "canonical_carry_m": round(canonical, 4), "tidy_near": None}
    verdict = judge_carry(names, initial, final, truth.goals, truth.config.table)
    return {
        "carry_m": round(verdict.carry_m, 4),
        "canonical_carry_m": round(verdict.canonical_carry_m, 4),
        "tidy_near": verdict.near,
        "not_near_reasons": list(verdict.reasons),
    }
