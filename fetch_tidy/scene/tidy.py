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
rows as above but sorted by footprint, largest first, whatever its class (a class's objects
kept together in a row when they fit), with plain gaps; ``in_place``, each
class's group as one straight line across the table (along y) centred as near as there is room
to where its objects stand now, its objects in the left-to-right order they stand in (the
shortest carries): the one built-in style whose layout depends on where the objects are.

Styles are a registry (:data:`STYLES`) of :class:`StyleEntry`: a layout function
``(names, table, style) -> (n, 3)`` goals and whether it reads the scene, registered by name here
or from another package under the entry-point group ``fetch_tidy.styles``. A style whose layout
depends on where the objects stand says so (``reads_scene=True``) and its layout takes a keyword
``at`` too: their current (x, y), (n, 2), or None where the layout is only checked to fit (the
scene sampler); :func:`reads_scene` tells such styles apart. The learned imaginers' weights files store the styles
they were trained with, so a new style never breaks a shipped file.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fetch_tidy import checks
from fetch_tidy.errors import ConfigError, SceneError
from fetch_tidy.plugins import Registry
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.table import Table

#: The built-in tidy styles, by name (every style, plugins included: :data:`STYLES`).
ARRANGEMENTS = ("rows", "columns", "size", "in_place")
#: The style asked for where none is named: the canonical one.
DEFAULT_STYLE = "rows"

#: Where a scene's objects stand now, (n, 2) x and y (or None where a layout is only checked to fit).
Positions = npt.NDArray[np.float64] | None
#: A tidy style's layout: goal (x, y, yaw) of each object of ``names`` on ``table``, in their order
#: (a style that reads the scene also takes ``at=``: :data:`Positions`).
Layout = Callable[..., npt.NDArray[np.float64]]
#: Grid step (m) of the places ``in_place`` tries for a group.
PLACE_STEP = 0.01


@dataclass(frozen=True)
class TidyStyle:
    """A tidy style: its arrangement (one of :data:`ARRANGEMENTS`) and spacing, metres."""

    gap: float = 0.03
    group_gap: float = 0.06
    row_gap: float = 0.06
    arrangement: str = DEFAULT_STYLE

    def __post_init__(self) -> None:
        checks.choice("tidy arrangement", self.arrangement, STYLES.names())
        for name in ("gap", "group_gap", "row_gap"):
            object.__setattr__(self, name, checks.real(f"tidy {name}", getattr(self, name), lo=0.0, hi=1.0))


def oriented_extents(name: str) -> tuple[float, float, float]:
    """(yaw, x extent, y extent) of ``name`` in the tidy layout: the long side along the row (y)."""
    hx, hy = object_info(name).half_extents
    if hx > hy:
        return math.pi / 2, 2 * hy, 2 * hx
    return 0.0, 2 * hx, 2 * hy


def tidy_layout(
    names: Sequence[str], table: Table, style: TidyStyle | None = None, at: npt.ArrayLike | None = None
) -> npt.NDArray[np.float64]:
    """Goal (x, y, yaw) of every object, in the order of ``names``; metres and radians (``style``
    default: ``TidyStyle()``, rows). ``at``: where the objects stand now, (n, 2) x and y, for the
    styles that read it (``in_place``; without it such a style lays the groups out around the
    middle of the reachable area, which checks that they fit).

    Raises:
        SceneError: the objects do not fit in the reachable part of the table.
    """
    style = TidyStyle() if style is None else style
    if not names:
        return np.zeros((0, 3))
    here = None
    if at is not None:
        here = np.asarray(at, dtype=np.float64)
        if here.shape != (len(names), 2) or not np.isfinite(here).all():
            raise ConfigError(f"at: need finite (x, y) of each of the {len(names)} objects; got shape {here.shape}")
    entry = STYLES.get(style.arrangement)
    goals = entry.layout(names, table, style, at=here) if entry.reads_scene else entry.layout(names, table, style)
    out = np.asarray(goals, dtype=np.float64).reshape(len(names), 3)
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
    """Every object in rows, sorted by footprint, largest first, whatever its class; objects of one
    class (of one size) stay together in a row when they fit, with plain gaps between all."""
    order = sorted(range(len(names)), key=lambda k: (-_area(names[k]), object_info(names[k]).class_id, k))
    groups = [object_info(n).class_id for n in names]
    every = range(len(names))
    return _in_rows(names, table, style, order, groups, {(a, b): style.gap for a in every for b in every})


def in_place(names: Sequence[str], table: Table, style: TidyStyle, at: Positions = None) -> npt.NDArray[np.float64]:
    """Each class's group as a line across the table, as near as there is room to where its objects stand.

    Groups are placed by :func:`place_groups`, each nearest its objects' centroid (``at``;
    without it, the middle of the reachable area) and ``group_gap`` from the others. Within its
    line a group keeps its objects' left-to-right order.
    """
    n = len(names)
    here = np.asarray(at, dtype=np.float64) if at is not None else None
    x_near, x_far = _band(table)
    middle = np.array([(x_near + x_far) / 2, table.center[1]])
    classes = sorted({object_info(nm).class_id for nm in names})
    groups, labels, members_of = [], [], []
    for cid in classes:
        members = [k for k in range(n) if object_info(names[k]).class_id == cid]
        if here is not None:  # left (high y) first, as a line lays its first object at the high end
            members.sort(key=lambda k: -here[k, 1])
        along, across = _lines(names, members, [0] * n, {}, style, 2 * table.work_half_width, x_far - x_near, 0.0, 0.0)
        off = np.array([[across[k], along[k]] for k in members])  # (x, y) of each member in its group
        ext = np.array([oriented_extents(names[k])[1:] for k in members])
        target = here[members].mean(0) if here is not None else middle
        groups.append((off, ext, target))
        labels.append(f"in_place: the {len(members)} {object_info(names[members[0]]).label} object(s)")
        members_of.append(members)
    out = np.zeros((n, 3))
    yaws = _yaws(names)
    for members, (off, _, _), centre in zip(
        members_of, groups, place_groups(groups, table, style.group_gap, labels), strict=True
    ):
        for k, o in zip(members, off, strict=True):
            out[k] = (*(centre + o), yaws[k])
    return out


#: A group of objects to place on the table (:func:`place_groups`): each object's (x, y) offset from
#: the group's centre (m, 2) and its footprint's x and y extents (m, 2), and the point (2,) the
#: group should stand nearest; metres.
Group = tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]


def place_groups(
    groups: Sequence[Group], table: Table, group_gap: float, labels: Sequence[str] | None = None
) -> list[npt.NDArray[np.float64]]:
    """Centre (x, y) of each group of ``groups``, in their order.

    Groups are placed one by one, the largest box first (ties: in the order given): each at the
    point of a :data:`PLACE_STEP` grid nearest its target where every object of it is within
    reach and its box keeps ``group_gap`` from the boxes of the groups placed before it.

    Raises:
        SceneError: no such point is left for a group (named by its ``labels`` entry).
    """
    boxes = [((off - ext / 2).min(0), (off + ext / 2).max(0)) for off, ext, _ in groups]
    order = sorted(range(len(groups)), key=lambda g: -float(np.prod(boxes[g][1] - boxes[g][0])))
    xs = np.arange(table.x_range[0], table.x_range[1] + 1e-9, PLACE_STEP)
    ys = np.arange(-table.work_half_width, table.work_half_width + 1e-9, PLACE_STEP) + table.center[1]
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), -1).reshape(-1, 2)
    placed: list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]] = []
    out: list[npt.NDArray[np.float64]] = [np.zeros(2)] * len(groups)
    half_gap = group_gap / 2
    for g in order:
        off, _, target = groups[g]
        lo, hi = boxes[g]
        ok = np.ones(len(grid), bool)
        for o in off:
            ok &= _reachable(table, grid + o)
        for plo, phi in placed:  # the grown boxes may not overlap
            ok &= ~np.all((grid + lo - half_gap < phi + half_gap) & (grid + hi + half_gap > plo - half_gap), 1)
        if not ok.any():
            what = labels[g] if labels is not None else f"group {g}"
            raise SceneError(f"{what}: no room left within reach")
        best = grid[ok][np.argmin(np.linalg.norm(grid[ok] - np.asarray(target), axis=1))]
        placed.append((best + lo, best + hi))
        out[g] = best
    return out


def _reachable(table: Table, xy: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
    """:meth:`Table.reachable` of many points (M, 2) at once."""
    r = np.hypot(xy[:, 0] - table.reach_center[0], xy[:, 1] - table.reach_center[1])
    x0, x1 = table.x_range
    return (
        (table.reach[0] <= r)
        & (r <= table.reach[1])
        & (np.abs(xy[:, 1] - table.center[1]) <= table.work_half_width)
        & (x0 <= xy[:, 0])
        & (xy[:, 0] <= x1)
    )


@dataclass(frozen=True)
class StyleEntry:
    """One tidy style: its layout (:data:`Layout`) and whether the layout depends on where the
    objects stand (then it takes ``at=``: :data:`Positions`), with a line saying what it does."""

    layout: Layout
    reads_scene: bool = False
    summary: str = ""


#: Tidy styles by name: the built-ins, then plugins (entry-point group ``fetch_tidy.styles``).
STYLES: Registry[StyleEntry] = Registry("tidy style", group="fetch_tidy.styles", entry_type=StyleEntry)
STYLES.register("rows", StyleEntry(rows, summary="class groups in rows across the table, in catalogue order"))
STYLES.register("columns", StyleEntry(columns, summary="class groups in lines front to back, side by side"))
STYLES.register("size", StyleEntry(by_size, summary="rows sorted by footprint, largest first"))
STYLES.register(
    "in_place", StyleEntry(in_place, reads_scene=True, summary="each class's line near where its objects stand")
)


def reads_scene(arrangement: str) -> bool:
    """Whether the layout of style ``arrangement`` depends on where the objects stand (its entry says)."""
    return STYLES.get(arrangement).reads_scene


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

    lines = _break_lines(names, order, groups, gap, width)
    return _stack_lines(names, lines, gap, style.row_gap, depth, (along_mid, across_mid))


def _break_lines(
    names: Sequence[str], order: list[int], groups: list[int], gap: Callable[[int, int], float], width: float
) -> list[list[int]]:
    """The objects of ``order`` in lines at most ``width`` long; a group starts a new line rather
    than break where it would fit whole in one."""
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
    return lines


def _stack_lines(
    names: Sequence[str],
    lines: list[list[int]],
    gap: Callable[[int, int], float],
    row_gap: float,
    depth: float,
    mid: tuple[float, float],
) -> tuple[list[float], list[float]]:
    """Each object's (along, across) coordinate: ``lines`` stacked ``row_gap`` apart, the block centred
    on ``mid`` (along, across); more than ``depth`` deep is an error."""
    along_mid, across_mid = mid
    depths = [max(oriented_extents(names[k])[1] for k in line) for line in lines]
    total = sum(depths) + row_gap * (len(lines) - 1)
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
        c += d + row_gap
    return along, across
