"""Cause attribution: every failed episode is put on the first stage that went wrong."""

from __future__ import annotations

import numpy as np
import pytest

from fetch_tidy.agents.base import PerceptionRecord
from fetch_tidy.harness.attribution import attributed, diagnose, stage_record
from fetch_tidy.harness.records import EpisodeRecord, Failure, FailureStage

NAMES = ["004_sugar_box", "004_sugar_box", "007_tuna_fish_can"]


def _move(failure: str) -> dict:
    """A move that did not place its object, as a version-1 record lists it (its reason's words only)."""
    name, reason = failure.split(": ", 1)
    return {
        "object": name,
        "slot": 0,
        "start": [0.5, 0.0, 0.0, 0.0],
        "target": [0.6, 0.0, 0.0],
        "to_buffer": False,
        "nearest_m": None,
        "placed": False,
        "reason": reason,
        "blocked_by": [],
        "refused": {},
        "tries": [],
        "plans": 1,
        "plans_failed": 0,
        "other_goals": 0,
    }


def _record(**changes):
    failures = changes.pop("move_failures", [])
    perceived = {k: changes.pop(k) for k in list(changes) if k in PERCEIVED}
    base = {
        "index": 0,
        "seed": 0,
        "n_objects": len(NAMES),
        "tidy": False,
        "untidy_reasons": [],
        "placement_rate": 0.0,
        "yaw_error_deg": [None] * len(NAMES),
        "upright": [True] * len(NAMES),
        "on_table": [True] * len(NAMES),
        "overlaps": [],
        "moves_deferred": 0,
        "move_log": [_move(f) for f in failures],
        "plans": 0,
        "plans_succeeded": 0,
        "plans_escalated": 0,
        "planning_times_s": [],
        "planning_wall_time_s": 0.0,
        "planning_wall_clock_nets": 0,
        "step_wall_time_s": 0.0,
        "episode_wall_time_s": 0.0,
        "sim_time_s": 0.0,
        "success": False,
        "objects": NAMES,
        "truncated": False,
        "gave_up": "",
        "position_error_m": [0.001, 0.002, 0.08],
        "placed": [True, True, False],
    }
    if perceived:
        facts = {
            "objects_missed": 0,
            "initial_position_error_m": [],
            "goal_fixes": [],
            "count_fixes": [],
            "imagination_s": 0.0,
            "perception_s": 0.0,
        }
        base.update({**facts, **perceived})
    return EpisodeRecord.from_json({**base, **changes})


PERCEIVED = (
    "perceived_objects",
    "perceived_counts_correct",
    "goal_count_consistent",
    "target_position_error_m",
    "initial_position_error_m",
    "initial_yaw_error_deg",
    "imagination_s",
)


def _perceiving(**changes):
    perceived = {
        "perceived_objects": NAMES,
        "perceived_counts_correct": True,
        "goal_count_consistent": True,
        "target_position_error_m": [0.004, 0.003, 0.002],
    }
    return _record(**{**perceived, **changes})


CASES = [
    (_record(success=True), None, ""),
    (
        _perceiving(perceived_objects=NAMES[:2], perceived_counts_correct=False),
        FailureStage.PERCEPTION,
        "perception: counted tuna_fish_can 0 for 1",
    ),
    (
        _perceiving(target_position_error_m=[0.004, 0.05, 0.2], goal_count_consistent=False),
        FailureStage.GOAL,
        "goal: 2 target(s) more than 3 cm from the canonical goal",
    ),
    (
        _perceiving(target_position_error_m=[0.004, 0.05, 0.002]),
        FailureStage.TARGETS,
        "targets: 1 target(s) more than 3 cm from the canonical goal",
    ),
    (_record(truncated=True, gave_up="out of steps"), FailureStage.TIME, "time: out of steps"),
    (
        _record(move_failures=["004_sugar_box: grasp missed", "007_tuna_fish_can: planning failed: no path"]),
        FailureStage.PLANNING,
        "planning: 007_tuna_fish_can: planning failed: no path",
    ),
    (
        _record(move_failures=["004_sugar_box: grasp missed", "004_sugar_box: slipped"]),
        FailureStage.GRASP_PLACE,
        "grasp/place: 004_sugar_box: slipped",
    ),
    (_record(), FailureStage.PLACEMENT, "placement: off its goal: tuna_fish_can 8.0 cm"),
    (_record(placed=[True, True, True]), FailureStage.PLACEMENT, "placement: footprints overlap"),
]


@pytest.mark.parametrize(("record", "stage", "cause"), CASES, ids=[c[2].split(":")[0] or "success" for c in CASES])
def test_each_failure_is_put_on_its_first_stage(record, stage, cause):
    failure = diagnose(record)
    assert (failure.stage if failure else None) == stage
    judged = attributed(record)
    assert judged.failure_cause == cause
    assert judged.failure_stage == stage
    assert EpisodeRecord.from_json(judged.to_json()) == judged  # written and read back, stage included


def test_perception_comes_before_the_moves_and_time_before_planning():
    record = _perceiving(perceived_counts_correct=False, perceived_objects=NAMES[:1], truncated=True)
    assert diagnose(record).stage is FailureStage.PERCEPTION
    record = _record(truncated=True, gave_up="x", move_failures=["a: planning failed: b"])
    assert diagnose(record) == Failure(FailureStage.TIME, "x")


def test_stage_record_matches_within_classes_and_counts_misses():
    initial = np.zeros((3, 7))
    initial[:, :4] = [[0.5, 0.1, 0.42, 1.0], [0.6, -0.1, 0.42, 1.0], [0.7, 0.0, 0.42, 1.0]]
    goals = np.array([[0.5, 0.2, 0.0], [0.5, 0.3, 0.0], [0.6, 0.0, 0.0]])
    seen = PerceptionRecord(
        perceived_objects=["004_sugar_box", "004_sugar_box"],  # the tuna can was missed
        # the two sugar boxes in the other order, 1 cm and 2 cm off: matched within the class;
        # the first is turned half a turn and 3 degrees (a box's heading is known modulo a half turn)
        initial_poses=[[0.61, -0.1, np.pi + np.radians(3.0)], [0.5, 0.12, 0.0]],
        goal_found=True,
        goal_count_consistent=False,
        goal_fixes=["added 007_tuna_fish_can"],
        targets=[[0.5, 0.3, 0.0], [0.5, 0.24, 0.0]],
        objects_without_target=0,
        setup_s=0.0,
        perception_s=0.2,
        imagination_s=0.1,
    )
    rec = stage_record(NAMES, seen, initial, goals)
    assert not rec.perceived_counts_correct and rec.objects_missed == 1
    assert sorted(rec.initial_position_error_m) == pytest.approx([0.01, 0.02])
    assert list(rec.initial_yaw_error_deg) == ["004_sugar_box"]  # the tuna can is symmetric
    assert sorted(rec.initial_yaw_error_deg["004_sugar_box"]) == pytest.approx([0.0, 3.0])
    assert sorted(rec.target_position_error_m) == pytest.approx([0.0, 0.04])
    assert rec.goal_fixes == ["added 007_tuna_fish_can"] and not rec.goal_count_consistent


def test_stage_summary_gives_heading_errors_where_records_have_them():
    from fetch_tidy.harness.summary import stage_summary

    staged = _perceiving(initial_position_error_m=[0.001], target_position_error_m=[0.01], imagination_s=0.5)
    older = stage_summary([staged])  # a record from before the heading errors were kept
    assert "initial_yaw_error_median_deg" not in older
    turns = {"004_sugar_box": [1.0, 2.0], "008_pudding_box": [9.0]}
    s = stage_summary([_perceiving(initial_position_error_m=[0.001], initial_yaw_error_deg=turns)])
    assert s["initial_yaw_error_median_deg"] == pytest.approx(2.0)
    assert 2.0 < s["initial_yaw_error_p99_deg"] <= 9.0
