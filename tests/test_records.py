"""Episode records: typed in memory, the same flat JSON on disk, and records of earlier versions still read."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from fetch_tidy.agents.skills.move_record import Outcome
from fetch_tidy.errors import StateFileError
from fetch_tidy.harness.records import SCHEMA_VERSION, EpisodeRecord, FailureStage, MoveRecord, StageFacts, TryRecord

#: A record an earlier version wrote (no ``schema_version``): a dev episode of the imagined agent.
OLD = json.loads((Path(__file__).parent / "data" / "episode_record_v1.json").read_text())


def test_an_old_record_reads_into_types_and_writes_back_its_fields():
    record = EpisodeRecord.from_json(OLD)
    assert isinstance(record.stages, StageFacts) and record.stages.perceived_objects == OLD["perceived_objects"]
    assert all(isinstance(m, MoveRecord) for m in record.move_log)
    assert all(isinstance(t, TryRecord) and isinstance(t.outcome, Outcome) for m in record.move_log for t in m.tries)
    written = record.to_json()
    assert written["schema_version"] == SCHEMA_VERSION
    added = {"schema_version", "failure_stage"}
    assert [k for k in written if k not in added] == list(OLD)  # every field kept, in its order, none invented
    for key, value in OLD.items():
        if key != "move_log":
            assert written[key] == value, key
    for old, new in zip(OLD["move_log"], written["move_log"], strict=True):
        assert {k: v for k, v in new.items() if k != "stage"} == old


def test_a_record_round_trips_with_its_stages():
    record = EpisodeRecord.from_json(OLD)
    move = dataclasses.replace(record.move_log[0], placed=False, reason="planning failed: no path", stage=None)
    failed = dataclasses.replace(
        record,
        success=False,
        move_log=[move],
        failure_stage=FailureStage.PLANNING,
        failure_detail=move.failure,
    )
    again = EpisodeRecord.from_json(json.loads(json.dumps(failed.to_json())))
    assert again == failed
    assert again.failure_cause == f"planning: {move.failure}"


def test_an_old_moves_stage_is_read_from_its_reason_and_a_new_ones_from_its_value():
    base = dict(OLD["move_log"][0], placed=False)
    assert MoveRecord.from_json({**base, "reason": "planning failed: no path"}).stage is FailureStage.PLANNING
    assert MoveRecord.from_json({**base, "reason": "object slipped"}).stage is FailureStage.GRASP_PLACE
    # a version-2 record says so itself, whatever its words
    assert MoveRecord.from_json({**base, "reason": "planning failed", "stage": "grasp/place"}).stage is (
        FailureStage.GRASP_PLACE
    )


@pytest.mark.parametrize(
    ("bad", "match"),
    [({}, "without index"), ([], "JSON object"), ({**OLD, "schema_version": 99}, "schema 99")],
    ids=["empty", "list", "future"],
)
def test_a_record_that_cannot_be_read_is_a_clear_error(bad, match):
    with pytest.raises(StateFileError, match=match):
        EpisodeRecord.from_json(bad)


def test_timings_are_what_differ_between_runs():
    record = EpisodeRecord.from_json(OLD)
    slower = dataclasses.replace(record, episode_wall_time_s=record.episode_wall_time_s + 5, video="x.mp4")
    assert slower != record and slower.without_timings() == record.without_timings()
