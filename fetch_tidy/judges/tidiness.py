"""The rule-free tidiness judge: is a table tidy, whatever arrangement it follows?

It knows no layout rule, only what makes any arrangement tidy. A table is tidy when

* every object stands upright on the table and no two footprints overlap;
* objects are squared to the table: every object that has a heading stands within
  :data:`YAW_TOL_DEG` of a table axis;
* the objects of each class form one group: linking two of them whenever their footprints are
  less than :data:`GROUP_GAP` apart connects them all;
* groups are not interleaved: no object of another class lies between two linked members;
* objects stand in lines: along one table axis, the objects' centres fall into at most
  ``n // 2 + 1`` lines (centres of a line within :data:`LINE_TOL` across it). With
  ``lines="class"`` (a style whose lines stand where each class stood, such as ``in_place``,
  need not line up with each other) each class's objects stand in one line instead.

``fetch_tidy.judges.arrangement`` is the other judge: it holds objects to the canonical goal of the env.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
import numpy.typing as npt

from fetch_tidy.geometry import quat_tilt, quat_yaw
from fetch_tidy.judges.arrangement import UPRIGHT_TOL
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.footprint import footprint_corners, footprints_overlap
from fetch_tidy.scene.table import Table

#: Largest heading away from a table axis that still counts as squared, degrees.
YAW_TOL_DEG = 15.0
#: Objects of one class whose footprints are closer than this are neighbours in a group, metres.
GROUP_GAP = 0.08
#: Centres this close across a line stand in that line, metres.
LINE_TOL = 0.025


@dataclass(frozen=True)
class TidyVerdict:
    """The tidiness judge's verdict: ``tidy`` and, when not, every reason (empty when tidy)."""

    tidy: bool
    reasons: tuple[str, ...]


#: What ``judge_tidiness`` asks of lines: the table's objects in few lines, or each class in one.
LINES = ("table", "class")


def judge_tidiness(
    names: Sequence[str], poses: npt.ArrayLike, table: Table, lines: Literal["table", "class"] = "table"
) -> TidyVerdict:
    """Judge a scene of objects ``names`` at ``poses`` (n, 7) (position, quaternion w x y z);
    ``lines``: :data:`LINES` (see the module's description)."""
    if lines not in LINES:
        raise ValueError(f"lines must be one of {LINES}, not {lines!r}")
    P = np.asarray(poses, dtype=np.float64).reshape(-1, 7)
    if len(names) != len(P):
        raise ValueError(f"{len(names)} names and {len(P)} poses; need one pose per object")
    if not len(P):
        raise ValueError("no objects to judge")
    flat = [(float(p[0]), float(p[1]), quat_yaw(p[3:])) for p in P]
    reasons: list[str] = []
    for name, p, f in zip(names, P, flat, strict=True):
        short = name.split("_", 1)[1]
        if quat_tilt(p[3:]) > UPRIGHT_TOL:
            reasons.append(f"{short} is not upright")
        if not (table.covers(p[0], p[1]) and abs(p[2] - table.height) < 0.02):
            reasons.append(f"{short} is not on the table")
        if not object_info(name).symmetric:
            off = abs(math.degrees(math.remainder(f[2], math.pi / 2)))
            if off > YAW_TOL_DEG:
                reasons.append(f"{short} is turned {off:.0f} deg from the table's axes")
    n = len(names)
    for i in range(n):
        for j in range(i + 1, n):
            if footprints_overlap(names[i], flat[i], names[j], flat[j], -0.004):
                reasons.append(f"{names[i].split('_', 1)[1]} and {names[j].split('_', 1)[1]} overlap")
    for name in sorted(set(names)):
        reasons += _group_reasons(name, names, flat)
    reasons += _table_lines(flat) if lines == "table" else _class_lines(names, flat)
    return TidyVerdict(not reasons, tuple(reasons))


def _fewest_lines(flat: Sequence[tuple[float, float, float]]) -> int:
    """Fewest lines along one table axis that hold the centres ``flat``."""
    return min(_lines(np.array([f[0] for f in flat])), _lines(np.array([f[1] for f in flat])))


def _table_lines(flat: list[tuple[float, float, float]]) -> list[str]:
    n, lines = len(flat), _fewest_lines(flat)
    if lines > n // 2 + 1:
        return [f"the {n} objects stand in {lines} lines at best; a tidy table has at most {n // 2 + 1}"]
    return []


def _class_lines(names: Sequence[str], flat: list[tuple[float, float, float]]) -> list[str]:
    out = []
    for name in sorted(set(names)):
        lines = _fewest_lines([f for f, n in zip(flat, names, strict=True) if n == name])
        if lines > 1:
            out.append(f"the {name.split('_', 1)[1]} stand in {lines} lines; each class stands in one")
    return out


def _group_reasons(name: str, names: Sequence[str], flat: list[tuple[float, float, float]]) -> list[str]:
    members = [i for i, n in enumerate(names) if n == name]
    if len(members) < 2:
        return []
    links = [
        (a, b)
        for k, a in enumerate(members)
        for b in members[k + 1 :]
        if footprints_overlap(name, flat[a], name, flat[b], 2 * GROUP_GAP)
    ]
    parent = {m: m for m in members}

    def root(m: int) -> int:
        while parent[m] != m:
            m = parent[m]
        return m

    for a, b in links:
        parent[root(a)] = root(b)
    out = []
    short = name.split("_", 1)[1]
    groups = len({root(m) for m in members})
    if groups > 1:
        out.append(f"the {len(members)} {short} stand in {groups} groups")
    for a, b in links:
        for o, other in enumerate(names):
            if other != name and _crosses(other, flat[o], flat[a], flat[b]):
                out.append(f"{other.split('_', 1)[1]} stands between two {short}")
                break
    return out


def _crosses(name: str, pose: tuple[float, float, float], a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """Does the segment between the centres ``a`` and ``b`` pass through the footprint of ``name``?"""
    poly = footprint_corners(name, pose).astype(np.float32)
    for t in np.linspace(0.0, 1.0, 21):
        x, y = a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])
        if cv2.pointPolygonTest(poly, (float(x), float(y)), False) > 0:
            return True
    return False


def _lines(values: npt.NDArray[np.float64]) -> int:
    """Fewest lines (clusters of width ``2 * LINE_TOL`` at most, greedy from the low end) holding ``values``."""
    v = np.sort(values)
    lines, start = 1, v[0]
    for x in v[1:]:
        if x - start > 2 * LINE_TOL:
            lines += 1
            start = x
    return lines
