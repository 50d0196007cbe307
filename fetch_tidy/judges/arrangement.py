"""The arrangement judge: is the table tidy? Per object and for the whole scene, from final object poses."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from fetch_tidy.assignment import match_within_classes
from fetch_tidy.geometry import quat_tilt, quat_yaw
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.footprint import footprints_overlap
from fetch_tidy.scene.table import Table

#: Position tolerance of a placed object, metres.
POSITION_TOL = 0.03
#: Yaw tolerance of a placed object (ignored for rotationally symmetric objects), degrees.
YAW_TOL_DEG = 15.0
#: Largest tilt from upright that still counts as standing, radians.
UPRIGHT_TOL = 0.2
#: Footprints may touch: they count as overlapping only when they intersect by more than this, metres.
OVERLAP_SLACK = 0.004


@dataclass(frozen=True)
class ObjectVerdict:
    """How one object ended up.

    Attributes:
        placed: within the position and yaw tolerances, upright and on the table.
        position_error: horizontal distance to its goal, metres.
        yaw_error_deg: heading error in degrees (None for symmetric objects).
        upright / on_table: standing within :data:`UPRIGHT_TOL`; resting on the table top.
    """

    placed: bool
    position_error: float
    yaw_error_deg: float | None
    upright: bool
    on_table: bool


@dataclass(frozen=True)
class Verdict:
    """The judge's verdict on a final scene: ``success`` needs every object placed and no overlap."""

    success: bool
    objects: list[ObjectVerdict]
    overlaps: list[tuple[int, int]] = field(default_factory=list)

    @property
    def placement_rate(self) -> float:
        """Fraction of objects placed."""
        return sum(o.placed for o in self.objects) / max(1, len(self.objects))


def judge_arrangement(
    names: Sequence[str],
    poses: npt.ArrayLike,
    goals: npt.ArrayLike,
    table: Table,
    position_tol: float = POSITION_TOL,
    yaw_tol_deg: float = YAW_TOL_DEG,
    interchangeable: bool = True,
) -> Verdict:
    """Judge a final scene.

    Args:
        names: object classes, one per object.
        poses: final poses (n, 7): footprint-centre position (metres) and quaternion (w, x, y, z).
        goals: goal (x, y, yaw) per object, (n, 3).
        table: the table (its top height and extent).
        interchangeable: objects of one class are alike, so any of them may stand on any goal of
            their class: goals are first assigned within each class to minimise the summed
            position errors. False holds each object to its own goal.
    """
    P = np.asarray(poses, dtype=np.float64).reshape(-1, 7)
    G = np.asarray(goals, dtype=np.float64).reshape(-1, 3)
    if not (len(names) == len(P) == len(G)):
        raise ValueError(f"{len(names)} names, {len(P)} poses and {len(G)} goals; need one each per object")
    if interchangeable:
        G = G[class_assignment(names, P[:, :2], G[:, :2])]
    verdicts = []
    flat = []
    for name, p, g in zip(names, P, G, strict=True):
        err = math.hypot(p[0] - g[0], p[1] - g[1])
        yaw = quat_yaw(p[3:])
        flat.append((float(p[0]), float(p[1]), yaw))
        err_rad = object_info(name).yaw_error(yaw, g[2])
        yaw_err = None if err_rad is None else math.degrees(err_rad)
        upright = bool(quat_tilt(p[3:]) <= UPRIGHT_TOL)
        on_table = bool(table.covers(p[0], p[1]) and abs(p[2] - table.height) < 0.02)
        ok = bool(err <= position_tol and (yaw_err is None or yaw_err <= yaw_tol_deg) and upright and on_table)
        verdicts.append(ObjectVerdict(ok, float(err), yaw_err, upright, on_table))
    overlaps = [
        (i, j)
        for i in range(len(names))
        for j in range(i + 1, len(names))
        if footprints_overlap(names[i], flat[i], names[j], flat[j], -OVERLAP_SLACK)
    ]
    return Verdict(all(v.placed for v in verdicts) and not overlaps and bool(verdicts), verdicts, overlaps)


def class_assignment(names: Sequence[str], points: npt.ArrayLike, targets: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """For each object, the index of the target of its own class it is assigned to: within each class
    the assignment that minimises the summed distances (Hungarian), targets listed per object."""
    order = np.arange(len(names))
    for m in match_within_classes(names, points, names, targets):
        order[m.i] = m.j
    return order
