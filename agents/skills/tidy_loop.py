"""The move loop every tidying agent shares: order the moves, pick and place, clear blocked grasps.

The agents differ only in what they believe: the oracle passes the simulator's object poses and
goals, the imagined-goal agent its camera estimates and the targets it read from its imagined goal.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from fetch_tidy.agents.base import EpisodeReport
from fetch_tidy.agents.skills.executor import EpisodeTruncated
from fetch_tidy.agents.skills.move_record import MoveReport, Sighting
from fetch_tidy.agents.skills.pick_place import PickPlace
from fetch_tidy.agents.skills.pick_place_config import PickPlaceConfig
from fetch_tidy.errors import ConfigError, SceneError
from fetch_tidy.geometry import quat_yaw
from fetch_tidy.motion.ordering import Move, at_goal, buffer_spot, next_move
from fetch_tidy.scene.table import Table

log = logging.getLogger(__name__)

Pose2 = tuple[float, float, float]


@dataclass(frozen=True)
class LoopConfig:
    """Settings of the move loop.

    Attributes:
        skill: pick-and-place settings (``skill.grasp`` picks physical or attach grasping).
        max_moves_per_object: moves allowed per object (buffer moves and re-placements included).
        clearance: free space the task ordering keeps around footprints, metres.
        retract: finish with the arm back in its tuck, out of the cameras' view.
        final_looks: after the retract, look again this many times: objects found off their goals
            (pushed while the arm hid them) are moved again.
    """

    skill: PickPlaceConfig = field(default_factory=PickPlaceConfig)
    max_moves_per_object: int = 4
    clearance: float = 0.015
    retract: bool = True
    final_looks: int = 1

    def __post_init__(self) -> None:
        if self.max_moves_per_object < 1:
            raise ConfigError(f"max_moves_per_object={self.max_moves_per_object}; must be >= 1")


def run_moves(
    skill: PickPlace,
    names: Sequence[str],
    observe: Callable[[], npt.NDArray[np.float64]],
    goals: Sequence[Pose2],
    table: Table,
    config: LoopConfig,
    home_q: npt.NDArray[np.float64],
    report: EpisodeReport,
    after_move: Callable[[MoveReport], None] | None = None,
) -> None:
    """Move every object to its goal (as ``observe`` and ``goals`` say), filling ``report``.

    ``observe()`` returns the believed object poses (n, 7); ``after_move`` is told each move's result.
    The report's steps and times are the skill's executor's at the end.
    """
    names = list(names)
    moves = np.zeros(len(names), int)
    given_up = np.zeros(len(names), bool)
    # Objects the skill could not even start on (no free grasp or place pose now, e.g. a
    # neighbour in the fingers' way): set aside until some other object has moved.
    waiting = np.zeros(len(names), bool)
    blocked: set[int] = set()  # objects in the way of the waiting ones
    try:
        for look in range(1 + (config.final_looks if config.retract else 0)):
            if look:
                # Back in the tuck, the cameras see the whole table: move what is off its goal again.
                flat = [_on_table(p) for p in observe()]
                if all(given_up[k] or at_goal(names[k], flat[k], goals[k]) for k in range(len(names))):
                    break
                waiting[:] = False
                blocked.clear()
                report.gave_up = ""
            state = (moves, given_up, waiting, blocked)
            _loop(skill, names, observe, goals, table, config, report, after_move, *state)
            if config.retract:
                report.other_plans.append(skill.retract(home_q))
    except EpisodeTruncated as exc:
        report.truncated = True
        report.gave_up = f"episode truncated: {exc}"
    if given_up.any() and not report.gave_up:
        report.gave_up = f"gave up on {int(given_up.sum())} object(s) after {config.max_moves_per_object} moves"
    ex = skill.executor
    report.steps, report.sim_time, report.step_wall_time = ex.steps, ex.steps * ex.dt, ex.step_time


@dataclass
class _LoopState:
    """What one pass of :func:`_loop` keeps between moves (the first four shared with :func:`run_moves`).

    Attributes:
        moves: moves made per object.
        given_up: objects given up on.
        waiting: objects the skill could not start on, set aside until another has moved.
        blocked: objects in the way of the waiting ones.
        retry: waiting objects to try again right after a blocker was moved away.
        refused: moves refused since the last executed one.
        parked: blockers taken to a buffer spot to clear a waiting object's way: they stay there
            while it waits (taking one back before the others in the way have gone blocks it again).
    """

    moves: npt.NDArray[np.int64]
    given_up: npt.NDArray[np.bool_]
    waiting: npt.NDArray[np.bool_]
    blocked: set[int]
    retry: list[int] = field(default_factory=list)
    refused: set[tuple[int, Pose2]] = field(default_factory=set)
    parked: set[int] = field(default_factory=set)


def _loop(
    skill: PickPlace,
    names: list[str],
    observe: Callable[[], npt.NDArray[np.float64]],
    goals: Sequence[Pose2],
    table: Table,
    config: LoopConfig,
    report: EpisodeReport,
    after_move: Callable[[MoveReport], None] | None,
    moves: npt.NDArray[np.int64],
    given_up: npt.NDArray[np.bool_],
    waiting: npt.NDArray[np.bool_],
    blocked: set[int],
) -> None:
    """Moves until every object is at its goal, given up on, or waiting with no way to clear it.

    A refused move (nothing was free, the robot did not move) changes nothing on the table, so it
    is not asked for again until some move has been executed: each pass without one either sets
    another object waiting or tries a move not refused yet, so the loop always ends."""
    state = _LoopState(moves, given_up, waiting, blocked)
    while True:
        flat = [_on_table(p) for p in observe()]
        move, stuck, clearing = _choose(state, names, flat, goals, table, config)
        if move is None and state.parked:
            # Nothing else clears the way: the parked objects go back to their goals (moves that
            # count), then the waiting objects are tried again.
            state.parked.clear()
            continue
        if move is None:
            if waiting.any():
                report.gave_up = _waiting_why(report, waiting)
            report.gave_up = stuck or report.gave_up
            break
        result = skill.move(move.index, move.target)
        result.to_buffer = move.to_buffer
        report.moves.append(result)
        if after_move is not None:
            after_move(result)
        if not result.placed:
            log.info("move of %s failed: %s", result.name, result.reason)
        if _settle(state, move, result, clearing) and moves[move.index] >= config.max_moves_per_object:
            k = move.index
            given_up[k] = not at_goal(names[k], _on_table(observe()[k]), goals[k])


def _choose(
    state: _LoopState, names: list[str], flat: list[Pose2], goals: Sequence[Pose2], table: Table, config: LoopConfig
) -> tuple[Move | None, str, bool]:
    """The next move: a waiting object to retry, else the ordering's next, else (objects waiting)
    a blocker to take aside; with why the ordering found none, and whether the move clears a way."""
    move: Move | None = None
    while state.retry and move is None:
        k = state.retry.pop(0)
        if not at_goal(names[k], flat[k], goals[k]) and _key(k, goals[k]) not in state.refused:
            move = Move(k, goals[k], False)
    stuck, clearing = "", False
    if move is None:
        done = (state.given_up | state.waiting).tolist()
        for j in state.parked:
            done[j] = True
        try:
            move = next_move(names, flat, list(goals), table, config.clearance, done)
        except SceneError as exc:
            stuck = str(exc)
    if move is None and state.waiting.any():
        # Stuck: a grasp is blocked by objects that will not move by themselves (e.g. already
        # at their goal). Take one of them to a buffer spot, then retry the blocked ones.
        move = _clear_way(
            names, flat, list(goals), table, state.blocked, state.given_up, config.clearance, state.refused
        )
        if move is not None:
            state.blocked.discard(move.index)
            state.retry = [int(k) for k in np.flatnonzero(state.waiting)]
            clearing = True
    return move, stuck, clearing


def _settle(state: _LoopState, move: Move, result: MoveReport, clearing: bool) -> bool:
    """Book a move's result: a refused one sets its object waiting; an executed one clears what
    waited (unless it took a blocker aside for objects still to retry) and counts. Whether it counted."""
    if not result.placed and not result.executed:
        state.waiting[move.index] = True
        state.blocked.update(result.blocked_by)
        state.refused.add(_key(move.index, move.target))
        return False
    state.refused.clear()
    if clearing and result.placed:
        state.parked.add(move.index)
    if not move.to_buffer or not state.retry:
        state.waiting[:] = False
        state.blocked.clear()
        state.parked.clear()
    state.moves[move.index] += 1
    return True


def _waiting_why(report: EpisodeReport, waiting: npt.NDArray[np.bool_]) -> str:
    """Why the loop ended with objects ``waiting``, from the reasons their last moves were refused."""
    last = {m.slot: m.reason for m in report.moves}
    why = Counter(last.get(int(k)) for k in np.flatnonzero(waiting))
    lost = {s.value: why.pop(s.value, 0) for s in Sighting if s is not Sighting.SEEN}
    posed = sum(why.values())
    return "; ".join(
        ([f"no grasp or place pose free for {posed} object(s)"] if posed else [])
        + [f"{n} object(s) {reason}" for reason, n in lost.items() if n]
    )


def _clear_way(
    names: list[str],
    flat: list[Pose2],
    goals: list[Pose2],
    table: Table,
    blocked: set[int],
    given_up: npt.NDArray[np.bool_],
    clearance: float,
    refused: set[tuple[int, Pose2]],
) -> Move | None:
    """A move of one object in the way of a blocked grasp to a buffer spot, not one of the
    ``refused`` moves (None if none can go)."""
    for j in sorted(blocked):
        if given_up[j]:
            continue
        spot = buffer_spot(j, names, flat, goals, table, clearance)
        if spot is not None and _key(j, spot) not in refused:
            return Move(j, spot, True)
    return None


def _key(index: int, target: Sequence[float]) -> tuple[int, Pose2]:
    """A move as a set member: its object and its target."""
    x, y, yaw = (float(v) for v in target)
    return index, (x, y, yaw)


def _on_table(pose: npt.NDArray[np.float64]) -> Pose2:
    """(x, y, yaw) of an upright object from its pose (x, y, z, qw, qx, qy, qz)."""
    return float(pose[0]), float(pose[1]), quat_yaw(pose[3:])
