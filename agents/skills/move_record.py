"""What one pick-and-place move reports: its outcome, each grasp attempt, the poses it refused."""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from enum import Enum

from fetch_tidy.motion.planner import PlanResult

#: How a move's failure reason starts when no collision-free path was found (the move's
#: ``planning_failed`` says so as a value; records written before it had only these words).
PLANNING_FAILED = "planning failed"


class Sighting(Enum):
    """What a look for an object a failed try may have moved found; a value other than ``SEEN``'s
    is the reason a move of it ends."""

    SEEN = ""  # standing where a grasp can take it
    NOT_SEEN = "not seen on the table since a failed try"  # knocked off, or fallen out of view
    LYING = "lying on its side since a failed try (a top-down grasp cannot stand it up)"


class Outcome(str, Enum):
    """How one grasp attempt of a move ended."""

    PLACED = "placed"  # the object was set down at its target
    RETRY = "retry"  # the grasp missed or the object slipped: try again
    FATAL = "fatal"  # a motion could not be planned or executed: give up the move


@dataclass(frozen=True)
class GraspTry:
    """One grasp attempt of a move, as the episode record lists it.

    Attributes:
        hand_yaw_deg / grip_height / width: the grasp (hand yaw in degrees, grip site above the
            object's bottom and the width between the fingers, metres).
        closed_at: control step at which the fingers closed on the object (-1: they never did).
        outcome: how it ended (:class:`Outcome`; equal to its value, ``"placed"``, ``"retry"`` or ``"fatal"``).
        reason: why the attempt failed ("" when placed).
        lift_deg: the lift's direction, degrees above the horizontal (90: straight up; less where
            the arm could not lift straight up and leaned away from its base).
    """

    hand_yaw_deg: float
    grip_height: float
    width: float
    closed_at: int
    outcome: Outcome
    reason: str
    lift_deg: float = 90.0


@dataclass
class MoveReport:
    """What happened when moving one object.

    Attributes:
        slot / name: the object.
        target: (x, y, yaw) it was taken to.
        placed: the skill released it at the target (the agent checks where it ended up).
        executed: the robot moved (False when no grasp or place pose was free, nothing was tried).
        blocked_by: when no grasp was free, the objects in the way.
        plans: every planning query of the move.
        reason: why the move failed ("" when placed); set with :meth:`set_reason`.
        planning_failed: the move failed because no collision-free path was found (its reason then
            starts with :data:`PLANNING_FAILED`).
        start: the object's believed pose when the move began: x, y (metres), yaw and tilt (degrees).
        nearest: distance from its centre to the nearest other object's centre, metres.
        refused: grasps and grasp + place pairs turned down while choosing, by reason (all attempts).
        tries: each grasp attempt the robot made.
        to_buffer: the target was a buffer spot, to clear the way for other objects (set by the move loop).
        other_goals: carries planned again toward another arm configuration of the same place
            pose, after no path was found to the first.
    """

    slot: int
    name: str
    target: tuple[float, float, float]
    placed: bool = False
    executed: bool = False
    blocked_by: tuple[int, ...] = ()
    plans: list[PlanResult] = field(default_factory=list)
    reason: str = ""
    start: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    nearest: float = math.inf
    refused: Counter[str] = field(default_factory=Counter)
    tries: list[GraspTry] = field(default_factory=list)
    to_buffer: bool = False
    other_goals: int = 0
    planning_failed: bool = False

    def set_reason(self, reason: str, planning: bool = False) -> None:
        """Say why the move failed (``""``: it has not), and whether that is a planning failure."""
        self.reason = reason
        self.planning_failed = planning

    @property
    def attempts(self) -> int:
        """Grasp attempts the robot made (1 when the first grasp held)."""
        return len(self.tries)
