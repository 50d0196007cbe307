"""The typed records a benchmark writes: one :class:`EpisodeRecord` per episode, its moves, tries and stage facts.

``results.json`` and ``episodes/epNNNN.json`` hold :meth:`EpisodeRecord.to_json`: the flat fields
every earlier run wrote, plus ``schema_version`` and each move's ``stage``. :meth:`EpisodeRecord.from_json`
reads both that and the records written before the schema had a version.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from enum import Enum
from typing import Any

from fetch_tidy.agents.skills.move_record import PLANNING_FAILED, MoveReport, Outcome
from fetch_tidy.errors import StateFileError

#: The version of :meth:`EpisodeRecord.to_json`; records without one are version 1.
SCHEMA_VERSION = 2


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


@dataclass(frozen=True)
class TryRecord:
    """One grasp attempt of a move (see :class:`~fetch_tidy.agents.skills.move_record.GraspTry`)."""

    hand_yaw_deg: float
    grip_height_m: float
    width_m: float
    closed_at_step: int
    outcome: Outcome
    reason: str
    lift_deg: float

    def to_json(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "outcome": self.outcome.value}

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> TryRecord:
        return cls(**{**d, "outcome": Outcome(d["outcome"])})


@dataclass(frozen=True)
class MoveRecord:
    """One move of an episode: the object, where it stood, what was refused and tried, how it ended.

    ``stage`` is where a move that did not place its object failed: ``PLANNING`` (no collision-free
    path) or ``GRASP_PLACE`` (anything else); None for a placed move.
    """

    object: str
    slot: int
    start: list[float]
    target: list[float]
    to_buffer: bool
    nearest_m: float | None
    placed: bool
    reason: str
    blocked_by: list[int]
    refused: dict[str, int]
    tries: list[TryRecord]
    plans: int
    plans_failed: int
    other_goals: int
    stage: FailureStage | None = None

    @classmethod
    def of(cls, m: MoveReport) -> MoveRecord:
        """The record of a move report, rounded as results store it."""
        stage = None if m.placed else FailureStage.PLANNING if m.planning_failed else FailureStage.GRASP_PLACE
        return cls(
            object=m.name,
            slot=m.slot,
            start=[round(v, 4 if i < 2 else 1) for i, v in enumerate(m.start)],
            target=[round(v, 4) for v in m.target],
            to_buffer=m.to_buffer,
            nearest_m=None if m.nearest == float("inf") else round(m.nearest, 4),
            placed=m.placed,
            reason=m.reason,
            blocked_by=list(m.blocked_by),
            refused=dict(sorted(m.refused.items())),
            tries=[
                TryRecord(
                    round(t.hand_yaw_deg, 1),
                    round(t.grip_height, 4),
                    round(t.width, 4),
                    t.closed_at,
                    Outcome(t.outcome),
                    t.reason,
                    t.lift_deg,
                )
                for t in m.tries
            ],
            plans=len(m.plans),
            plans_failed=sum(not p.success for p in m.plans),
            other_goals=m.other_goals,
            stage=stage,
        )

    @property
    def failure(self) -> str:
        """``"OBJECT: REASON"``, as the episode's ``move_failures`` lists a move that did not place."""
        return f"{self.object}: {self.reason}"

    def to_json(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["tries"] = [t.to_json() for t in self.tries]
        d["stage"] = None if self.stage is None else self.stage.value
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> MoveRecord:
        d = dict(d)
        d["tries"] = [TryRecord.from_json(t) for t in d["tries"]]
        if "stage" in d:
            d["stage"] = None if d["stage"] is None else FailureStage(d["stage"])
        elif not d["placed"]:  # version 1: the stage was only in the reason's words
            d["stage"] = FailureStage.PLANNING if PLANNING_FAILED in d["reason"] else FailureStage.GRASP_PLACE
        return cls(**d)


@dataclass(frozen=True)
class StageFacts:
    """What the benchmark found of an agent that perceives, against the simulator's truth
    (:func:`~fetch_tidy.harness.attribution.stage_record`): its reading of the table, its goal, its targets."""

    perceived_objects: list[str]
    perceived_counts_correct: bool
    objects_missed: int
    initial_position_error_m: list[float]
    goal_count_consistent: bool
    goal_fixes: list[str]
    count_fixes: list[str]
    target_position_error_m: list[float]
    imagination_s: float
    perception_s: float
    initial_yaw_error_deg: dict[str, list[float]] | None = None  # None: a record from before it was kept


#: The fields of an episode that are timings (or a path) and differ between runs of one command.
TIMING_FIELDS = ("planning_times_s", "planning_wall_time_s", "step_wall_time_s", "episode_wall_time_s", "video")


@dataclass(frozen=True)
class EpisodeRecord:
    """One judged episode: the table's verdict, the agent's moves, plans and times, the stage facts
    of an agent that perceives, and the first stage that went wrong.

    Lists run over the episode's objects in slot order (``objects``, ``placed``, ``position_error_m``, ...).
    """

    index: int
    seed: int
    n_objects: int
    objects: list[str]
    success: bool
    tidy: bool
    untidy_reasons: list[str]
    placement_rate: float
    placed: list[bool]
    position_error_m: list[float]
    yaw_error_deg: list[float | None]
    upright: list[bool]
    on_table: list[bool]
    overlaps: list[Any]
    moves_deferred: int
    move_log: list[MoveRecord]
    plans: int
    plans_succeeded: int
    plans_escalated: int
    planning_times_s: list[float]
    planning_wall_time_s: float
    planning_wall_clock_nets: int
    step_wall_time_s: float
    episode_wall_time_s: float
    sim_time_s: float
    truncated: bool
    gave_up: str
    carry_m: float | None = None
    canonical_carry_m: float | None = None
    tidy_near: bool | None = None
    not_near_reasons: list[str] | None = None
    video: str | None = None
    stages: StageFacts | None = None
    failure_stage: FailureStage | None = None
    failure_detail: str = ""

    # What older code read as fields of their own, computed from the moves.
    @property
    def moves(self) -> int:
        return len(self.move_log)

    @property
    def moves_placed(self) -> int:
        return sum(m.placed for m in self.move_log)

    @property
    def grasp_attempts(self) -> int:
        return sum(len(m.tries) for m in self.move_log)

    @property
    def grasp_retries(self) -> int:
        return sum(max(0, len(m.tries) - 1) for m in self.move_log)

    @property
    def move_failures(self) -> list[str]:
        return [m.failure for m in self.move_log if not m.placed]

    @property
    def failure_cause(self) -> str:
        """``"STAGE: DETAIL"`` of a failed episode ("" for a success)."""
        return "" if self.failure_stage is None else f"{self.failure_stage.value}: {self.failure_detail}"

    def without_timings(self) -> EpisodeRecord:
        """This record with its timings and video path blanked, to compare runs of one command."""
        facts = self.stages
        if facts is not None:
            facts = dataclasses.replace(facts, imagination_s=0.0, perception_s=0.0)
        return dataclasses.replace(
            self,
            planning_times_s=[],
            planning_wall_time_s=0.0,
            step_wall_time_s=0.0,
            episode_wall_time_s=0.0,
            video=None,
            stages=None
            if self.stages is None
            else dataclasses.replace(self.stages, imagination_s=0.0, perception_s=0.0),
        )

    def to_json(self) -> dict[str, Any]:
        """The flat JSON object ``results.json`` stores: the keys of every earlier version, in their
        order, then ``failure_stage`` and ``schema_version``."""
        d: dict[str, Any] = {name: getattr(self, name) for name in _LEADING}
        d["move_log"] = [m.to_json() for m in self.move_log]
        d.update({name: getattr(self, name) for name in _TRAILING})
        if self.carry_m is not None:
            d.update(carry_m=self.carry_m, canonical_carry_m=self.canonical_carry_m, tidy_near=self.tidy_near)
            if self.not_near_reasons is not None:
                d["not_near_reasons"] = self.not_near_reasons
        d["video"] = self.video
        if self.stages is not None:
            facts = dataclasses.asdict(self.stages)
            yaw = facts.pop("initial_yaw_error_deg")
            order = list(facts)
            if yaw is not None:
                order.insert(order.index("initial_position_error_m") + 1, "initial_yaw_error_deg")
                facts["initial_yaw_error_deg"] = yaw
            d.update({k: facts[k] for k in order})
        d["failure_cause"] = self.failure_cause
        d["failure_stage"] = None if self.failure_stage is None else self.failure_stage.value
        d["schema_version"] = SCHEMA_VERSION
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> EpisodeRecord:
        """A record as :meth:`to_json` wrote it, or as a version-1 record (no ``schema_version``) did;
        a record that is neither is a :class:`~fetch_tidy.errors.StateFileError` saying what it lacks."""
        if not isinstance(d, dict):
            raise StateFileError(f"an episode record must be a JSON object, not {type(d).__name__}")
        version = d.get("schema_version", 1)
        if version not in (1, SCHEMA_VERSION):
            raise StateFileError(f"an episode record of schema {version!r}; this version reads 1 and {SCHEMA_VERSION}")
        fields = {f.name: f for f in dataclasses.fields(cls)}
        required = [n for n, f in fields.items() if f.default is dataclasses.MISSING]
        missing = [n for n in required if n not in d]
        if missing:
            raise StateFileError(f"an episode record without {', '.join(missing)}")
        plain = set(fields) - {"move_log", "stages", "failure_stage", "failure_detail"}
        kwargs: dict[str, Any] = {k: d[k] for k in plain if k in d}
        kwargs["move_log"] = [MoveRecord.from_json(m) for m in d["move_log"]]
        if "perceived_counts_correct" in d:
            kwargs["stages"] = StageFacts(
                **{f.name: d[f.name] for f in dataclasses.fields(StageFacts) if f.name in d},
            )
        cause = d.get("failure_cause", "")
        if cause:
            if version == 1:  # the stage was stored only as the cause's first words
                stage = FailureStage(cause.partition(": ")[0])
            else:
                stage = FailureStage(d["failure_stage"])
            kwargs["failure_stage"] = stage
            kwargs["failure_detail"] = cause[len(stage.value) + 2 :]
        return cls(**kwargs)


#: The record's keys before the move log, and after it up to the carry judge's, in the stored order.
_LEADING = (
    "index",
    "seed",
    "n_objects",
    "objects",
    "success",
    "tidy",
    "untidy_reasons",
    "placement_rate",
    "placed",
    "position_error_m",
    "yaw_error_deg",
    "upright",
    "on_table",
    "overlaps",
    "moves",
    "moves_placed",
    "moves_deferred",
    "grasp_attempts",
    "grasp_retries",
    "move_failures",
)
_TRAILING = (
    "plans",
    "plans_succeeded",
    "plans_escalated",
    "planning_times_s",
    "planning_wall_time_s",
    "planning_wall_clock_nets",
    "step_wall_time_s",
    "episode_wall_time_s",
    "sim_time_s",
    "truncated",
    "gave_up",
)
