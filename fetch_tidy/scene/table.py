"""The table and the part of it the Fetch can reach."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fetch_tidy import checks
from fetch_tidy.errors import ConfigError
from fetch_tidy.geometry import yaw_quat


@dataclass(frozen=True)
class Table:
    """A rectangular table in front of the Fetch (base at the origin facing +x); metres.

    Attributes:
        center: (x, y) of the table top's centre.
        half_size: (x, y) half extents of the top.
        height: z of the top surface.
        reach_center: (x, y) of the shoulder pan axis, from which reach is measured.
        reach: (min, max) horizontal distance from ``reach_center`` at which the
            gripper can take an object from above (measured with the IK solver,
            grip point 5 cm above the top: see ``studies/reach_map.py``).
        work_half_width: objects are placed with |y| at most this.
        margin: keep-out band along the table's edges.
    """

    center: tuple[float, float] = (0.68, 0.0)
    half_size: tuple[float, float] = (0.33, 0.60)
    height: float = 0.42
    reach_center: tuple[float, float] = (0.033, 0.0)
    reach: tuple[float, float] = (0.36, 0.75)
    work_half_width: float = 0.45
    margin: float = 0.03

    def __post_init__(self) -> None:
        def put(name: str, value: object) -> None:
            object.__setattr__(self, name, value)

        # Every field finite and of its type, then the relations between them (metres; a table the
        # Fetch can stand at: within 5 m of it, at most 2 m high).
        put("center", _pair("table center", self.center, -5.0, 5.0))
        put("half_size", _pair("table half_size", self.half_size, 0.0, 5.0, positive=True))
        put("height", checks.real("table height", self.height, hi=2.0, positive=True))
        put("reach_center", _pair("table reach_center", self.reach_center, -5.0, 5.0))
        put("reach", _pair("table reach", self.reach, 0.0, 5.0, positive=True))
        put("work_half_width", checks.real("table work_half_width", self.work_half_width, hi=5.0, positive=True))
        put("margin", checks.real("table margin", self.margin, lo=0.0, hi=min(self.half_size)))
        if not self.reach[0] < self.reach[1]:
            raise ConfigError(f"table reach={self.reach}; need 0 < min < max")

    @property
    def x_range(self) -> tuple[float, float]:
        """(min, max) x of the usable top (inside the margin)."""
        return (self.center[0] - self.half_size[0] + self.margin, self.center[0] + self.half_size[0] - self.margin)

    @property
    def y_range(self) -> tuple[float, float]:
        """(min, max) y of the usable top (inside the margin)."""
        return (self.center[1] - self.half_size[1] + self.margin, self.center[1] + self.half_size[1] - self.margin)

    def reachable(self, x: float, y: float) -> bool:
        """True when an object centred at (x, y) is on the work area and within reach."""
        r = math.hypot(x - self.reach_center[0], y - self.reach_center[1])
        x0, x1 = self.x_range
        return self.reach[0] <= r <= self.reach[1] and abs(y - self.center[1]) <= self.work_half_width and x0 <= x <= x1

    def covers(self, x: float, y: float) -> bool:
        """True when the point (x, y) lies over the table top (edges included, no margin)."""
        return abs(x - self.center[0]) <= self.half_size[0] and abs(y - self.center[1]) <= self.half_size[1]

    def footprint_on_table(self, corners_xy: list[tuple[float, float]]) -> bool:
        """True when every corner lies inside the usable top."""
        x0, x1 = self.x_range
        y0, y1 = self.y_range
        return all(x0 <= x <= x1 and y0 <= y <= y1 for x, y in corners_xy)

    def standing(self, goals: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Poses (n, 7) of objects standing upright on the top at ``goals`` ((n, 3): x, y, yaw), as
        the judges take them: footprint-centre position and quaternion (w, x, y, z)."""
        g = np.asarray(goals, dtype=np.float64).reshape(-1, 3)
        return np.array([[x, y, self.height, *yaw_quat(yaw)] for x, y, yaw in g]).reshape(-1, 7)


def _pair(label: str, value: object, lo: float, hi: float, positive: bool = False) -> tuple[float, float]:
    """Two finite numbers within [lo, hi] (> 0 when ``positive``) as a tuple of floats."""
    pair = checks.sequence(label, value, "(0.5, 0.5)")
    if len(pair) != 2:
        raise ConfigError(f"{label}={value!r}; must be two numbers (x, y)")
    a, b = (checks.real(label, v, lo=None if positive else lo, hi=hi, positive=positive) for v in pair)
    return a, b
