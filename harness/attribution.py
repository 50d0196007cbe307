"""Where an episode lost its success: the imagined-goal agent's stage facts, computed by the
benchmark from the simulator's truth (the agent never sees it), and one failure stage per failed
episode (:class:`FailureStage`, carried by the :class:`~fetch_tidy.harness.records.EpisodeRecord`)."""

from __future__ import annotations

import dataclasses
import math
from collections import Counter
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from fetch_tidy.agents.base import PerceptionRecord
from fetch_tidy.assignment import Match, match_within_classes
from fetch_tidy.geometry import quat_yaw
from fetch_tidy.harness.records import EpisodeRecord, Failure, FailureStage, StageFacts
from fetch_tidy.judges.arrangement import POSITION_TOL
from fetch_tidy.scene.catalog import object_info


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
) -> StageFacts:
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
    return StageFacts(
        perceived_objects=perceived,
        perceived_counts_correct=Counter(perceived) == Counter(names),
        objects_missed=missed,
        initial_position_error_m=[round(e, 5) for e in init_err],
        goal_count_consistent=bool(seen.goal_count_consistent),
        goal_fixes=list(seen.goal_fixes),
        count_fixes=list(seen.count_fixes),
        target_position_error_m=[round(e, 5) for e in tgt_err],
        imagination_s=seen.imagination_s,
        perception_s=seen.perception_s,
        initial_yaw_error_deg=initial_yaw_errors(perceived, est, init, seen_at),
    )


def diagnose(record: EpisodeRecord) -> Failure | None:
    """The first stage that went wrong in an episode (None for a success).

    Perception, goal and target checks apply to records of agents that perceive (the imagined-goal
    agent's :func:`stage_record` facts); then time, planning, grasping and placement for every agent.
    """
    if record.success:
        return None
    facts = record.stages
    if facts is not None:
        if not facts.perceived_counts_correct:
            seen = Counter(facts.perceived_objects)
            truth = Counter(record.objects)
            diff = ", ".join(
                f"{n.split('_', 1)[1]} {seen.get(n, 0)} for {truth.get(n, 0)}"
                for n in sorted(set(seen) | set(truth))
                if seen.get(n, 0) != truth.get(n, 0)
            )
            return Failure(FailureStage.PERCEPTION, f"counted {diff}")
        far = [e for e in facts.target_position_error_m if e > POSITION_TOL]
        if far:
            stage = FailureStage.TARGETS if facts.goal_count_consistent else FailureStage.GOAL
            return Failure(stage, f"{len(far)} target(s) more than {POSITION_TOL * 100:.0f} cm from the canonical goal")
    if record.truncated:
        return Failure(FailureStage.TIME, str(record.gave_up))
    failed = [m for m in record.move_log if not m.placed]
    planning = [m for m in failed if m.stage is FailureStage.PLANNING]
    if planning:
        return Failure(FailureStage.PLANNING, planning[0].failure)
    if failed:
        return Failure(FailureStage.GRASP_PLACE, failed[-1].failure)
    off = [
        f"{n.split('_', 1)[1]} {e * 100:.1f} cm"
        for n, e, p in zip(record.objects, record.position_error_m, record.placed, strict=True)
        if not p
    ]
    if off:
        return Failure(FailureStage.PLACEMENT, "off its goal: " + ", ".join(off))
    return Failure(FailureStage.PLACEMENT, "footprints overlap")


def attributed(record: EpisodeRecord) -> EpisodeRecord:
    """``record`` with its failure stage and detail set from :func:`diagnose`."""
    failure = diagnose(record)
    if failure is None:
        return dataclasses.replace(record, failure_stage=None, failure_detail="")
    return dataclasses.replace(record, failure_stage=failure.stage, failure_detail=failure.detail)
