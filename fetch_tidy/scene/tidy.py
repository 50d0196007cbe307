"""Tidy rules: where each object of a scene goes when the table is tidy, in one of several styles.

Pure functions of the object list and the table. The canonical style, ``rows``: objects of
one class are grouped together and the groups come in catalogue order. Every object stands
upright, turned so that its long side lies along the row (yaw 0 or pi/2), so the gripper
closes across the short side, from the gaps between rows. Objects go into straight rows
across the table (along y, from the robot's left to its right); the first row is the one
nearest the robot. Neighbours in a row are ``gap`` apart (``group_gap`` between classes) so
an open gripper fits between them; rows are ``row_gap`` apart. A group that does not fit in
what is left of a row starts the next one. The whole block is centred in the table's
reachable band.

The other styles (``TidyStyle.arrangement``): ``columns``, the same class groups in lines
running front to back (along x), side by side from left to right; ``size``, every object in
rows as above but sorted by footprint, largest first, whatever its class.

Styles are a registry (:data:`STYLES`): a style is a function ``(names, table, style) -> (n, 3)``
goals, registered by name here or from another package under the entry-point group
``fetch_tidy.styles``. The learned imaginers' weights files store the styles they were trained
with, so a new style never breaks a shipped file.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fetch_tidy import checks
from fetch_tidy.errors import ConfigError, SceneError
from fetch_tidy.registry import Registry
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.table import Table

#: The built-in tidy styles, by name (every style, plugins included: :data:`STYLES`).
ARRANGEMENTS = ("rows", "columns", "size")

#: A tidy style's layout: goal (x, y, yaw) of each object of ``names`` on ``table``, in their order.
Layout = Callable[[Sequence[str], Table, "TidyStyle"], npt.NDArray[np.float64]]


@dataclass(frozen=True)
class TidyStyle:
    """A tidy style: its arrangement (one of :data:`ARRANGEMENTS`) and spacing, metres."""

    gap: float = 0.03
    group_gap: float = 0.06
    row_gap: float = 0.06
    arrangement: str = "rows"

    def __post_init__(self) -> None:
        checks.choice("tidy arrangement", self.arrangement, STYLES.names())
        if min(self.gap, self.group_gap, self.row_gap) < 0:
            raise ConfigError("tidy gaps must be >= 0")


def oriented_extents(name: str) -> tuple[float, float, float]:
    """(yaw, x extent, y extent) of ``name`` in the tidy layout: the long side along the row (y)."""
    hx, hy = object_info(name).half_extents
    if hx > hy:
        return math.pi / 2, 2 * hy, 2 * hx
    return 0.0, 2 * hx, 2 * hy


def tidy_layout(names: Sequence[str], table: Table, style: TidyStyle | None = None) -> npt.NDArray[np.float64]:
    """Goal (x, y, yaw) of every object, in the order of ``names``; metres and radians (``style``
    default: ``TidyStyle()``, rows).

    Raises:
        SceneError: the objects do not fit in the reachable part of the table.
    """
    style = TidyStyle() if style is None else style
    if not names:
        return np.zeros((0, 3))
    out = np.asarray(STYLES.get(style.arrangement)(names, table, style), dtype=np.float64).reshape(len(names), 3)
    for k, (gx, gy, _) in enumerate(out):
        if not table.reachable(gx, gy):
            raise SceneError(f"tidy spot of {names[k]} at ({gx:.2f}, {gy:.2f}) is out of reach; fewer objects fit")
    return out


def _band(table: Table) -> tuple[float, float]:
    """(near, far) x of the table's reachable band."""
    x_lo, x_hi = table.x_range
    return max(x_lo, table.reach_center[0] + table.reach[0]), min(x_hi, table.reach_center[0] + table.reach[1])


def _by_class(names: Sequence[str]) -> tuple[list[int], list[int]]:
    order = sorted(range(len(names)), key=lambda i: (object_info(names[i]).class_id, i))
    return order, [object_info(n).class_id for n in names]


def _in_rows(
    names: Sequence[str], table: Table, style: TidyStyle, order: list[int], groups: list[int], gaps: dict
) -> npt.NDArray[np.float64]:
    """Lines across the table (along y), stacked from the robot outward."""
    x_near, x_far = _band(table)
    along, across = _lines(
        names,
        order,
        groups,
        gaps,
        style,
        2 * table.work_half_width,
        x_far - x_near,
        table.center[1],
        (x_near + x_far) / 2,
    )
    out = np.zeros((len(names), 3))
    for k, (a, c, yaw) in enumerate(zip(along, across, _yaws(names), strict=True)):
        out[k] = (c, a, yaw)
    return out


def rows(names: Sequence[str], table: Table, style: TidyStyle) -> npt.NDArray[np.float64]:
    """Class groups in catalogue order, in rows across the table (the canonical style)."""
    return _in_rows(names, table, style, *_by_class(names), {})


def columns(names: Sequence[str], table: Table, style: TidyStyle) -> npt.NDArray[np.float64]:
    """Class groups in lines running front to back (along x), side by side from left to right."""
    x_near, x_far = _band(table)
    order, groups = _by_class(names)
    x_mid = (x_near + x_far) / 2
    along, across = _lines(
        names, order, groups, {}, style, x_far - x_near, 2 * table.work_half_width, x_mid, table.center[1]
    )
    out = np.zeros((len(names), 3))
    for k, (a, c, yaw) in enumerate(zip(along, across, _yaws(names), strict=True)):
        out[k] = (a, c, yaw - math.pi / 2)
    return out


def by_size(names: Sequence[str], table: Table, style: TidyStyle) -> npt.NDArray[np.float64]:
    """Every object in rows, sorted by footprint, largest first, whatever its class."""
    order = sorted(range(len(names)), key=lambda k: (-_area(names[k]), object_info(names[k]).class_id, k))
    groups = list(range(len(names)))  # every object its own group, with plain gaps between all
    return _in_rows(names, table, style, order, groups, {(a, b): style.gap for a in groups for b in groups})


#: Tidy styles by name: the built-ins, then plugins (entry-point group ``fetch_tidy.styles``).
STYLES: Registry[Layout] = Registry("tidy style", group="fetch_tidy.styles")
for _name, _layout in zip(ARRANGEMENTS, (rows, columns, by_size), strict=True):
    STYLES.register(_name, _layout)


def _area(name: str) -> float:
    hx, hy = object_info(name).half_extents
    return 4 * hx * hy


def _yaws(names: Sequence[str]) -> list[float]:
    return [oriented_extents(n)[0] for n in names]


def _lines(
    names: Sequence[str],
    order: list[int],
    groups: list[int],
    gaps: dict[tuple[int, int], float],
    style: TidyStyle,
    width: float,
    depth: float,
    along_mid: float,
    across_mid: float,
) -> tuple[list[float], list[float]]:
    """Lay objects (in ``order``) into lines at most ``width`` long, lines stacked ``depth`` deep.

    Returns each object's coordinate along its line (each line centred on ``along_mid``,
    the first object at the high end) and across the lines (the block centred on
    ``across_mid``, the first line at the low end).
    Objects of one group stay together in a line when they fit; ``gaps`` overrides the gap
    between two objects (default: ``gap`` within a group, ``group_gap`` between groups).
    """

    def gap(a: int, b: int) -> float:
        if (a, b) in gaps:
            return gaps[(a, b)]
        return style.gap if groups[a] == groups[b] else style.group_gap

    lines: list[list[int]] = [[]]
    used = 0.0
    i = 0
    while i < len(order):
        group = [k for k in order[i:] if groups[k] == groups[order[i]]]
        group_w = sum(oriented_extents(names[j])[2] for j in group) + sum(
            gap(a, b) for a, b in zip(group, group[1:], strict=False)
        )
        for k in group:
            w = oriented_extents(names[k])[2]
            if w > width:
                raise SceneError(f"{names[k]} is wider than the work area ({width:.2f} m)")
            need = w + (gap(lines[-1][-1], k) if lines[-1] else 0.0)
            starts_group = k == group[0]
            if lines[-1] and (
                used + need > width or (starts_group and used + need - w + group_w > width and group_w <= width)
            ):
                lines.append([])
                used, need = 0.0, w
            lines[-1].append(k)
            used += need
        i += len(group)
    depths = [max(oriented_extents(names[k])[1] for k in line) for line in lines]
    total = sum(depths) + style.row_gap * (len(lines) - 1)
    if total > depth:
        raise SceneError(
            f"{len(names)} objects need {len(lines)} lines, {total:.2f} m deep; the reachable band is "
            f"{depth:.2f} m deep (fewer or smaller objects fit)"
        )
    along = [0.0] * len(names)
    across = [0.0] * len(names)
    c = across_mid - total / 2
    for line, d in zip(lines, depths, strict=True):
        widths = [oriented_extents(names[k])[2] for k in line]
        line_gaps = [gap(a, b) for a, b in zip(line, line[1:], strict=False)]
        line_w = sum(widths) + sum(line_gaps)
        a = along_mid + line_w / 2
        for j, k in enumerate(line):
            a -= widths[j] / 2
            along[k] = a
            across[k] = c + d / 2
            a -= widths[j] / 2 + (line_gaps[j] if j < len(line_gaps) else 0.0)
        c += d + style.row_gap
    return along, across
