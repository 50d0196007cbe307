"""Joint-space motion planning of the Fetch arm with OMPL (RRT-Connect by default)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from fetch_tidy import checks
from fetch_tidy.errors import ConfigError
from fetch_tidy.motion.collision import CollisionChecker
from fetch_tidy.plugins import Registry

#: Planners by name: each entry makes an OMPL planner from a ``SpaceInformation``. The built-ins
#: are OMPL's geometric planners; another package adds one under the entry-point group
#: ``fetch_tidy.planners`` (``name = "my_package.planners:make_my_planner"``).
PLANNERS: Registry[Callable[[Any], Any]] = Registry("planner", group="fetch_tidy.planners")
for _name in ("RRTConnect", "RRT", "RRTstar", "PRM", "KPIECE1", "BKPIECE1", "LBKPIECE1"):
    PLANNERS.register(_name, getattr(og, _name))

ou.setLogLevel(ou.LogLevel.LOG_WARN)


def _seed_ompl(seed: int) -> None:
    """Seed OMPL's process-wide seed generator. Every planner, sampler and path simplifier made
    after this draws its own seed from it, so an attempt built right after seeding samples the
    same way whatever the process planned before (OMPL logs an error that earlier generators keep
    their state, which is the point: they are not used again)."""
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)  # OMPL rejects seed 0
    finally:
        ou.setLogLevel(ou.LogLevel.LOG_WARN)


@dataclass(frozen=True)
class PlannerConfig:
    """Settings of :class:`MotionPlanner`.

    Attributes:
        planner: OMPL planner name, one of :data:`PLANNERS`.
        max_checks: collision checks of the first planning attempt. This budget, not the clock,
            ends an attempt, so a plan does not depend on how busy the machine is.
        timeout: wall seconds of the first attempt, a safety net behind ``max_checks``.
        attempts: attempts (each with a fresh planner, freshly seeded) before giving up.
        escalation: each further attempt gets this many times the previous one's check budget
            and wall-clock net: easy queries stay cheap, hard ones (a tall object carried out
            of a crowded corner) get the search they need before the move is given up.
        resolution: collision-check step along edges, radians (max-norm).
        simplify: shorten and smooth the path with OMPL's path simplifier (deterministic).
    """

    planner: str = "RRTConnect"
    max_checks: int = 20000
    timeout: float = 5.0
    attempts: int = 3
    escalation: float = 2.0
    resolution: float = 0.02
    simplify: bool = True

    def __post_init__(self) -> None:
        checks.choice("planner", self.planner, PLANNERS.names())
        if self.timeout <= 0 or self.attempts < 1 or self.resolution <= 0 or self.max_checks < 1:
            raise ConfigError("timeout and resolution must be positive, attempts and max_checks >= 1")
        if self.escalation < 1:
            raise ConfigError(f"escalation={self.escalation}; must be >= 1 (budgets never shrink)")

    def budget(self, attempt: int) -> tuple[int, float]:
        """Collision checks and wall-clock net (seconds) of ``attempt`` (1 for the first)."""
        scale = self.escalation ** (attempt - 1)
        return int(round(self.max_checks * scale)), self.timeout * scale


@dataclass
class PlanResult:
    """Outcome of a planning query.

    Attributes:
        success: a collision-free path was found.
        path: (n, 8) waypoints, start first, goal last (empty on failure).
        planning_time: wall seconds spent, all attempts and simplification included.
        attempts: attempts used.
        checks: collision checks made.
        reason: why it failed ("" on success).
        wall_clock_nets: attempts the wall-clock net (``timeout``) ended before the check budget:
            only then can a plan depend on how busy the machine is, so it is recorded.
    """

    success: bool
    path: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 8)))
    planning_time: float = 0.0
    attempts: int = 0
    checks: int = 0
    reason: str = ""
    wall_clock_nets: int = 0


class MotionPlanner:
    """Plans collision-free torso + arm paths between configurations.

    Args:
        checker: collision checker holding the world to avoid.
        lower / upper: joint limits (8,) of torso + arm.
        config: planner settings.
        seed: seed of the plans' sampling. Each attempt reseeds OMPL from it, the query's number
            and the attempt's, so a planner's plans depend on its seed and its own queries only,
            not on what else the process planned (e.g. an earlier episode).
    """

    def __init__(
        self,
        checker: CollisionChecker,
        lower: npt.ArrayLike,
        upper: npt.ArrayLike,
        config: PlannerConfig | None = None,
        seed: int = 0,
    ) -> None:
        self.checker = checker
        self.config = config or PlannerConfig()
        self.lower = np.asarray(lower, dtype=np.float64)
        self.upper = np.asarray(upper, dtype=np.float64)
        self.dim = len(self.lower)
        self.seed = int(seed)
        self.queries = 0  # planning queries so far: each samples with its own seed
        self._space = ob.RealVectorStateSpace(self.dim)
        bounds = ob.RealVectorBounds(self.dim)
        for i in range(self.dim):
            bounds.setLow(i, float(self.lower[i]))
            bounds.setHigh(i, float(self.upper[i]))
        self._space.setBounds(bounds)
        self._extent = float(self._space.getMaximumExtent())

    def _state(self, q: npt.NDArray[np.float64]) -> ob.State:
        s = self._space.allocState()
        for i in range(self.dim):
            s[i] = float(q[i])
        return s

    def _valid(self, s: ob.State) -> bool:
        return self.checker.is_free([s[i] for i in range(self.dim)])

    def plan(self, q_start: npt.ArrayLike, q_goal: npt.ArrayLike) -> PlanResult:
        """A collision-free path from ``q_start`` to ``q_goal`` (torso + arm, (8,) each)."""
        t0 = time.perf_counter()
        c0 = self.checker.checks
        self.queries += 1
        start = np.clip(np.asarray(q_start, dtype=np.float64), self.lower, self.upper)
        goal = np.asarray(q_goal, dtype=np.float64)
        if np.any(goal < self.lower - 1e-3) or np.any(goal > self.upper + 1e-3):
            return self._fail("goal outside the joint limits", t0, c0, 0)
        goal = np.clip(goal, self.lower, self.upper)  # IK may overshoot a limit by a hair
        for label, q in (("start", start), ("goal", goal)):
            hits = self.checker.collisions(q)
            if hits:
                a, b, dist = hits[0]
                return self._fail(f"{label} in collision: {a} / {b} ({dist * 100:.1f} cm)", t0, c0, 0)
        # A straight line is the best path when it is free: no sampling needed.
        if self.checker.segment_free(start, goal, self.config.resolution):
            return PlanResult(True, np.stack([start, goal]), time.perf_counter() - t0, 0, self.checker.checks - c0)
        cfg = self.config
        nets = 0
        for attempt in range(1, cfg.attempts + 1):
            _seed_ompl(hash((self.seed, self.queries, attempt)))
            ss = og.SimpleSetup(self._space)
            ss.setStateValidityChecker(self._valid)
            si = ss.getSpaceInformation()
            si.setStateValidityCheckingResolution(cfg.resolution / self._extent)
            ss.setPlanner(PLANNERS.get(cfg.planner)(si))
            ss.setStartAndGoalStates(self._state(start), self._state(goal))
            net = [False]
            stop = self._stop(*cfg.budget(attempt), net)
            solved = ss.solve(ob.PlannerTerminationCondition(stop))
            nets += net[0]
            if bool(solved) and ss.haveExactSolutionPath():
                path = ss.getSolutionPath()
                if cfg.simplify:
                    ss.getPathSimplifier().simplifyMax(path)
                states = path.getStates()
                path = np.array([[s[i] for i in range(self.dim)] for s in states])
                return PlanResult(True, path, time.perf_counter() - t0, attempt, self.checker.checks - c0, "", nets)
        budgets = ", ".join(str(cfg.budget(a)[0]) for a in range(1, cfg.attempts + 1))
        why = f"no path in {cfg.attempts} attempts of {cfg.planner} ({budgets} checks)"
        if nets:
            why += f"; the wall-clock net ({cfg.timeout:g} s, escalating) ended {nets} of them first"
        return self._fail(why, t0, c0, cfg.attempts, nets)

    def _stop(self, max_checks: int, timeout: float, net: list[bool]) -> Callable[[], bool]:
        """An attempt's termination condition from now: after ``max_checks`` collision checks, or
        (the wall-clock net, then recorded in ``net[0]``) after ``timeout`` seconds."""
        c_start, t_start = self.checker.checks, time.perf_counter()

        def stop() -> bool:
            if self.checker.checks - c_start > max_checks:
                return True
            net[0] = time.perf_counter() - t_start > timeout
            return net[0]

        return stop

    def _fail(self, reason: str, t0: float, c0: int, attempts: int, nets: int = 0) -> PlanResult:
        return PlanResult(
            False, np.zeros((0, self.dim)), time.perf_counter() - t0, attempts, self.checker.checks - c0, reason, nets
        )
