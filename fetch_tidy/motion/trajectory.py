"""Time-parameterised joint trajectories: trapezoidal speed profiles along joint-space polylines."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fetch_tidy.errors import ConfigError

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class _Piece:
    """A polyline traversed with one trapezoidal profile of its path parameter ``u``."""

    waypoints: Array  # (m, dof)
    knots: Array  # (m,) u at each waypoint, 0 first
    duration: float
    ramp: float  # acceleration time

    def sample(self, t: float) -> Array:
        u = _trapezoid_fraction(t, self.duration, self.ramp) * self.knots[-1]
        k = int(np.clip(np.searchsorted(self.knots, u, side="right") - 1, 0, len(self.knots) - 2))
        span = self.knots[k + 1] - self.knots[k]
        f = 0.0 if span <= 0 else (u - self.knots[k]) / span
        return self.waypoints[k] + (self.waypoints[k + 1] - self.waypoints[k]) * min(max(f, 0.0), 1.0)


@dataclass(frozen=True)
class Trajectory:
    """A joint trajectory made of pieces that each start and end at rest.

    Attributes:
        waypoints: (n, dof) joint values it passes through.
        pieces: the timed polylines, in order.
    """

    waypoints: Array
    pieces: tuple[_Piece, ...]

    @property
    def duration(self) -> float:
        """Total seconds."""
        return float(sum(p.duration for p in self.pieces))

    def sample(self, t: float) -> Array:
        """Joint values (dof,) at time ``t`` seconds (clamped to the ends)."""
        for p in self.pieces:
            if t < p.duration:
                return p.sample(max(t, 0.0))
            t -= p.duration
        return self.waypoints[-1].copy()


def _trapezoid_fraction(t: float, total: float, ramp: float) -> float:
    """Fraction of the distance covered at time ``t`` of a trapezoidal profile lasting ``total``."""
    if total <= 0:
        return 1.0
    cruise = total - 2 * ramp
    v = 1.0 / (ramp + cruise)  # peak speed for unit distance
    if t < ramp:
        return 0.5 * v / ramp * t * t
    if t < ramp + cruise:
        return 0.5 * v * ramp + v * (t - ramp)
    td = max(total - t, 0.0)
    return 1.0 - 0.5 * v / ramp * td * td


def _piece(w: Array, vmax: Array, amax: Array) -> _Piece:
    """Time the polyline ``w`` with one profile: joint speeds within ``vmax``, accelerations within ``amax``.

    The path parameter advances by each segment's time at full speed, so the
    parameter's speed limit is 1; its acceleration limit is the tightest of the
    joints' over the segments (exact on straight polylines, the curvature at
    corners of dense paths is neglected).
    """
    delta = np.abs(np.diff(w, axis=0))
    lengths = (delta / vmax).max(axis=1)
    knots = np.concatenate([[0.0], np.cumsum(lengths)])
    total = float(knots[-1])
    if total <= 0:
        return _Piece(w, knots, 0.0, 0.0)
    moving = lengths > 0
    # d q_i / d u = delta_i / length; joint acceleration = that times u''.
    ua = float(np.min(amax[None, :] * lengths[moving, None] / np.maximum(delta[moving], 1e-12)))
    if total * ua > 1.0:  # reaches full speed (u' = 1)
        ramp = 1.0 / ua
        return _Piece(w, knots, total + ramp, ramp)
    duration = 2.0 * float(np.sqrt(total / ua))
    return _Piece(w, knots, duration, duration / 2.0)


def time_parameterize(
    waypoints: npt.ArrayLike,
    velocity: npt.ArrayLike,
    acceleration: npt.ArrayLike,
    speed_scale: float = 1.0,
    stop_at_waypoints: bool = True,
    min_duration: float = 0.0,
) -> Trajectory:
    """Time ``waypoints`` ((n, dof)) within the joint velocity and acceleration limits ((dof,) each).

    Every joint moves along the straight segments between waypoints (the ones a
    planner checked), all joints together. With ``stop_at_waypoints`` the arm stops
    at each waypoint (a sparse planned path); without, it goes through them with one
    speed profile (a dense path such as a straight-line approach). ``speed_scale``
    in (0, 1] scales both limits down. A trajectory shorter than ``min_duration`` seconds is
    slowed to last that long (the same path and profile, uniformly slower in time).
    """
    w = np.atleast_2d(np.asarray(waypoints, dtype=np.float64))
    if not 0 < speed_scale <= 1:
        raise ConfigError(f"speed_scale={speed_scale}; allowed: (0, 1]")
    vmax = np.asarray(velocity, dtype=np.float64) * speed_scale
    amax = np.asarray(acceleration, dtype=np.float64) * speed_scale
    if vmax.shape != (w.shape[1],) or amax.shape != vmax.shape or (vmax <= 0).any() or (amax <= 0).any():
        raise ConfigError(f"velocity and acceleration limits must be positive with {w.shape[1]} entries")
    if len(w) < 2:
        return Trajectory(w, ())
    if stop_at_waypoints:
        pieces = tuple(_piece(w[k : k + 2], vmax, amax) for k in range(len(w) - 1))
    else:
        pieces = (_piece(w, vmax, amax),)
    total = sum(p.duration for p in pieces)
    if 0 < total < min_duration:
        f = min_duration / total
        pieces = tuple(_Piece(p.waypoints, p.knots, p.duration * f, p.ramp * f) for p in pieces)
    return Trajectory(w, pieces)
