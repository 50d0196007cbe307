"""Settings of the pick-and-place skill: how it grasps, how fast and how far it moves, what it keeps clear of."""

from __future__ import annotations

from dataclasses import dataclass, field

from fetch_tidy import checks
from fetch_tidy.errors import ConfigError
from fetch_tidy.motion.planner import PlannerConfig

#: How a held object is held: by friction alone, or welded to the hand (the thesis's set-up).
GRASP_MODES = ("physical", "attach")


@dataclass(frozen=True)
class PickPlaceConfig:
    """Settings of :class:`~fetch_tidy.agents.skills.pick_place.PickPlace`.

    Attributes:
        grasp: ``"physical"`` (friction only, the default) or ``"attach"`` (a weld while
            held, for comparison with the thesis's Gazebo set-up).
        max_attempts: grasp attempts per move (a missed or slipped grasp is retried).
        approach: fingertips start the descent this far above the object's top, metres.
        lift: the held object is lifted at least this far before the transit, and higher
            when needed to clear the tallest other object by 3 cm, metres.
        place_drop: the object is released this far above the table, metres.
        speed / carry_speed: fractions of the joint limits for free transits and transits
            while holding (and the hand's last correction before a place).
        line_mps: top speed of the grip site along straight approaches, lifts and retreats,
            m/s; the joints stay within their full limits (the torso's 0.1 m/s among them).
        clearance: distance kept from the table and objects while planning, metres.
        carry_clearance: distance kept between a held object and the world, metres.
        carry_tilt: largest tilt of the gripper from pointing down while holding, radians.
        planner: motion planner settings.
    """

    grasp: str = "physical"
    max_attempts: int = 3
    approach: float = 0.05
    lift: float = 0.10
    place_drop: float = 0.004
    speed: float = 1.0
    line_mps: float = 0.05
    carry_speed: float = 0.6
    clearance: float = 0.01
    carry_clearance: float = 0.025
    carry_tilt: float = 0.3
    planner: PlannerConfig = field(default_factory=PlannerConfig)

    def __post_init__(self) -> None:
        checks.choice("grasp", self.grasp, GRASP_MODES)
        if self.max_attempts < 1:
            raise ConfigError(f"max_attempts={self.max_attempts}; must be >= 1")
        for name in ("speed", "carry_speed"):
            v = getattr(self, name)
            if not 0 < v <= 1:
                raise ConfigError(f"{name}={v}; allowed: (0, 1]")
        if not 0 < self.line_mps <= 1:
            raise ConfigError(f"line_mps={self.line_mps}; allowed: (0, 1] m/s")
