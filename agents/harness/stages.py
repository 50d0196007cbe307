"""Where an episode of the imagined-goal agent lost its success: one record per pipeline stage,
computed by the benchmark from the simulator's truth (the agent never sees it), and one cause
per failed episode."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np
import numpy.typing as npt

from fetch_tidy.agents.base import PerceptionRecord
from fetch_tidy.agents.skills.move_record import PLANNING_FAILED
from fetch_tidy.assignment import Match, match_within_classes
from fetch_tidy.carry import carry, judge_carry
from fetch_tidy.geometry import quat_yaw
from fetch_tidy.judge import POSITION_TOL, Verdict, judge_arrangement
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.tidy import reads_scene
from fetch_tidy.tidiness import TidyVerdict, judge_tidiness


def judge_final(core: Any) -> tuple[list[str], npt.NDArray[np.float64], Verdict, TidyVerdict]:
    """The episode's objects, their final poses, and both judges' verdicts, from the simulator."""
    names = list(core.object_names)
    final = np.asarray(core.object_poses())
    table = core.config.table
    return names, final, judge_arrangement(names, final, core.goal_poses, table), judge_tidiness(names, final, table)


def judge_near(style: str, names: list[str], initial: Any, final: Any, core: Any) -> dict[str, Any]:
    """The carry judge's record of an episode (:mod:`fetch_tidy.carry`): the carry of the final table
    and of the canonical layout for every style; whether the table is tidy near where it stood (and
    why not) for a style whose layout reads the scene, None for the others."""
    if not reads_scene(style):  # the carries only: the verdict's tidiness check would go unused
        moved, canonical = carry(names, initial, final), carry(names, initial, core.goal_poses)
        return {"carry_m": round(moved, 4), "canonical_carry_m": round(canonical, 4), "tidy_near": None}
    verdict = judge_carry(names, initial, final, core.goal_poses, core.config.table)
    return {
        "carry_m": round(verdict.carry_m, 4),
        "canonical_carry_m": round(verdict.canonical_carry_m, 4),
        "tidy_near": verdict.near,
        "not_near_reasons": list(verdict.reasons),
    }


def matched_errors(
    names: Sequence[str], points: npt.ArrayLike, true_names: Sequence[str], truth: npt.ArrayLike
) -> tuple[list[float], int, list[Match]]:
    """Distances (metres) between ``points`` and ``truth`` matched within each class (least summed
    distance), how many true objects got no match, and the matches."""
    matches = match_within_classes(names, points, true_names, truth)
    return [m.distance for m in matches], len(true_names) - len(matches), matches


def initial_yaw_errors(
    names: Sequence[str], est: npt.NDArray[np.float64], init: npt.NDArray[np.float64], matches: Sequence[Match]
) -> dict[str, list[float]]:
    """Heading errors (degrees, modulo a box's half turn) of the perceived initial poses ``est``
    ((n, 3): x, y, yaw, of objects ``names``) against the true ``init`` ((m, 7)), per class, for
    the ``matches`` of the position errors; symmetric classes have none."""
    out: dict[str, list[float]] = {}
    for m in matches:
        error = object_info(names[m.i]).yaw_error(float(est[m.i, 2]), quat_yaw(init[m.j, 3:]))
        if error is not None:
            out.setdefault(names[m.i], []).append(round(math.degrees(error), 2))
    return out


def stage_record(
    names: Sequence[str], seen: PerceptionRecord, initial: npt.ArrayLike, goals: npt.ArrayLike
) -> dict[str, Any]:
    """Per-stage facts of one episode: did perception count the table right and how far off were its
    initial poses; did the imagined goal hold the table's objects; how far were the targets the
    agent chose from the env's canonical goals."""
    perceived = list(seen.perceived_objects)
    est = np.asarray(seen.initial_poses, dtype=np.float64).reshape(-1, 3)
    targets = np.asarray(seen.targets, dtype=np.float64).reshape(-1, 3)
    init = np.asarray(initial, dtype=np.float64).reshape(-1, 7)
    goal = np.asarray(goals, dtype=np.float64).reshape(-1, 3)
    init_err, missed, seen_at = matched_errors(perceived, est[:, :2], names, init[:, :2])
    tgt_err, _, _ = matched_errors(perceived, targets[:, :2], names, goal[:, :2])
    return {
        "perceived_objects": perceived,
        "perceived_counts_correct": Counter(perceived) == Counter(names),
        "objects_missed": missed,
        "initial_position_error_m": [round(e, 5) for e in init_err],
        "initial_yaw_error_deg": initial_yaw_errors(perceived, est, init, seen_at),
        "goal_count_consistent": bool(seen.goal_count_consistent),
        "goal_fixes": list(seen.goal_fixes),
        "count_fixes": list(seen.count_fixes),
        "target_position_error_m": [round(e, 5) for e in tgt_err],
        "imagination_s": seen.imagination_s,
        "perception_s": seen.perception_s,
    }


class FailureStage(str, Enum):
    """The pipeline stage an episode failed at, in the order a cause is looked for."""

    PERCEPTION = "perception"
    GOAL = "goal"
    TARGETS = "targets"
    TIME = "time"
    PLANNING = "planning"
    GRASP_PLACE = "grasp/place"
    PLACEMENT = "placement"


@dataclass(frozen=True)
class Failure:
    """Why an episode failed: the first stage that went wrong and what it did."""

    stage: FailureStage
    detail: str

    def __str__(self) -> str:
        return f"{self.stage.value}: {self.detail}"


def diagnose(record: dict[str, Any]) -> Failure | None:
    """The first stage that went wrong in an episode record (None for a success).

    Perception, goal and target checks apply to records of agents that perceive (the imagined-goal
    agent's :func:`stage_record` fields); then time, planning, grasping and placement for every agent.
    """
    if record["success"]:
        return None
    if "perceived_counts_correct" in record:
        if not record["perceived_counts_correct"]:
            seen = Counter(record["perceived_objects"])
            truth = Counter(record["objects"])
            diff = ", ".join(
                f"{n.split('_', 1)[1]} {seen.get(n, 0)} for {truth.get(n, 0)}"
                for n in sorted(set(seen) | set(truth))
                if seen.get(n, 0) != truth.get(n, 0)
            )
            return Failure(FailureStage.PERCEPTION, f"counted {diff}")
        far = [e for e in record["target_position_error_m"] if e > POSITION_TOL]
        if far:
            stage = FailureStage.TARGETS if record["goal_count_consistent"] else FailureStage.GOAL
            return Failure(stage, f"{len(far)} target(s) more than {POSITION_TOL * 100:.0f} cm from the canonical goal")
    if record["truncated"]:
        return Failure(FailureStage.TIME, str(record["gave_up"]))
    failures = record["move_failures"]
    planning = [f for f in failures if PLANNING_FAILED in f]
    if planning:
        return Failure(FailureStage.PLANNING, planning[0])
    if failures:
        return Failure(FailureStage.GRASP_PLACE, failures[-1])
    off = [
        f"{n.split('_', 1)[1]} {e * 100:.1f} cm"
        for n, e, p in zip(record["objects"], record["position_error_m"], record["placed"], strict=True)
        if not p
    ]
    if off:
        return Failure(FailureStage.PLACEMENT, "off its goal: " + ", ".join(off))
    return Failure(FailureStage.PLACEMENT, "footprints overlap")


def failure_cause(record: dict[str, Any]) -> str:
    """The first stage that went wrong in a failed episode, as the record stores it ("" for a success)."""
    failure = diagnose(record)
    return "" if failure is None else str(failure)


def cause_stage(cause: str) -> FailureStage | None:
    """The stage of a stored ``failure_cause`` string (None for "")."""
    return FailureStage(cause.split(": ", 1)[0]) if cause else None
