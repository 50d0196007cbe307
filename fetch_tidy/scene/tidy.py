"""The canonical tidy rule: where each object of a scene goes when the table is tidy.

A pure function of the object list and the table. Objects of one class are
grouped together and the groups come in catalogue order. Every object stands
upright, turned so that its long side lies along the row (yaw 0 or pi/2), so
the gripper closes across the short side, from the gaps between rows. Objects go into straight rows across
the table (along y, from the robot's left to its right); the first row is the
one nearest the robot. Neighbours in a row are ``gap`` apart (``group_gap``
between classes) so an open gripper fits between them; rows are ``row_gap``
apart. A group that does not fit in what is left of a row starts the next one.
The whole block is centred in the table's reachable band.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fetch_tidy.errors import SceneError
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.table import Table


@dataclass(frozen=True)
class TidyStyle:
    """Spacing of the canonical layout, metres."""

    gap: float = 0.03
    group_gap: float = 0.06
    row_gap: float = 0.06


def oriented_extents(name: str) -> tuple[float, float, float]:
    """(yaw, x extent, y extent) of ``name`` in the tidy layout: the long side along the row (y)."""
    hx, hy = object_info(name).half_extents
    if hx > hy:
        return math.pi / 2, 2 * hy, 2 * hx
    return 0.0, 2 * hx, 2 * hy


def tidy_layout(names: Sequence[str], table: Table, style: TidyStyle = TidyStyle()) -> npt.NDArray[np.float64]:
    """Goal (x, y, yaw) of every object, in the order of ``names``; metres and radians.

    Raises:
        SceneError: the objects do not fit in the reachable part of the table.
    """
    if not names:
        return np.zeros((0, 3))
    order = sorted(range(len(names)), key=lambda i: (object_info(names[i]).class_id, i))
    width = 2 * table.work_half_width
    rows: list[list[int]] = [[]]
    used = 0.0
    i = 0
    while i < len(order):
        cls = names[order[i]]
        group = [k for k in order[i:] if names[k] == cls]
        for k in group:
            w = oriented_extents(names[k])[2]
            if rows[-1]:
                same = names[rows[-1][-1]] == cls
                need = (style.gap if same else style.group_gap) + w
            else:
                need = w
            group_w = sum(oriented_extents(names[j])[2] for j in group) + style.gap * (len(group) - 1)
            starts_group = k == group[0]
            if rows[-1] and (
                used + need > width or (starts_group and used + style.group_gap + group_w > width and group_w <= width)
            ):
                rows.append([])
                used = 0.0
                need = w
            if w > width:
                raise SceneError(f"{names[k]} is wider than the work area ({width:.2f} m)")
            rows[-1].append(k)
            used += need
        i += len(group)
    depths = [max(oriented_extents(names[k])[1] for k in row) for row in rows]
    total = sum(depths) + style.row_gap * (len(rows) - 1)
    x_lo, x_hi = table.x_range
    x_near = max(x_lo, table.reach_center[0] + table.reach[0])
    x_far = min(x_hi, table.reach_center[0] + table.reach[1])
    if total > x_far - x_near:
        raise SceneError(
            f"{len(names)} objects need {len(rows)} rows, {total:.2f} m deep; the reachable band is "
            f"{x_far - x_near:.2f} m deep (fewer or smaller objects fit)"
        )
    out = np.zeros((len(names), 3))
    x = (x_near + x_far) / 2 - total / 2
    for row, depth in zip(rows, depths, strict=True):
        xc = x + depth / 2
        widths = [oriented_extents(names[k])[2] for k in row]
        gaps = [style.gap if names[a] == names[b] else style.group_gap for a, b in zip(row, row[1:], strict=False)]
        row_w = sum(widths) + sum(gaps)
        y = table.center[1] + row_w / 2
        for j, k in enumerate(row):
            y -= widths[j] / 2
            out[k] = (xc, y, oriented_extents(names[k])[0])
            y -= widths[j] / 2 + (gaps[j] if j < len(gaps) else 0.0)
        x += depth + style.row_gap
    for k, (gx, gy, _) in enumerate(out):
        if not table.reachable(gx, gy):
            raise SceneError(f"tidy spot of {names[k]} at ({gx:.2f}, {gy:.2f}) is out of reach; fewer objects fit")
    return out
