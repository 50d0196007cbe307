"""Sample a messy scene: which objects, and where they are dropped on the table."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from fetch_tidy.errors import SceneError
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import TidyStyle, tidy_layout


def sample_classes(
    rng: np.random.Generator,
    pool: Sequence[str],
    count: int,
    table: Table,
    style: TidyStyle = TidyStyle(),
    tries: int = 200,
) -> list[str]:
    """Draw ``count`` class names from ``pool`` with repeats, such that their tidy layout fits.

    Raises:
        SceneError: no draw of ``count`` objects fits the table after ``tries`` attempts.
    """
    for _ in range(tries):
        names = [str(pool[i]) for i in rng.integers(0, len(pool), size=count)]
        try:
            tidy_layout(names, table, style)
        except SceneError:
            continue
        return names
    raise SceneError(f"no {count} objects drawn from {list(pool)} fit the tidy layout on this table")


def sample_drop_poses(
    rng: np.random.Generator,
    names: Sequence[str],
    table: Table,
    clearance: float = 0.01,
    tries: int = 300,
    restarts: int = 30,
) -> npt.NDArray[np.float64]:
    """Random non-overlapping (x, y, yaw) drop spots in the reachable area, one per name (footprint circles).

    Largest objects are placed first; each gets ``tries`` random spots, and the
    whole placement starts over up to ``restarts`` times.

    Raises:
        SceneError: the objects could not be spread without overlap.
    """
    for _ in range(restarts):
        poses = _try_drop_poses(rng, names, table, clearance, tries)
        if poses is not None:
            return poses
    raise SceneError(f"could not place {len(names)} objects without overlap in the reachable area")


def _try_drop_poses(
    rng: np.random.Generator, names: Sequence[str], table: Table, clearance: float, tries: int
) -> npt.NDArray[np.float64] | None:
    x_lo, x_hi = table.x_range
    out = np.zeros((len(names), 3))
    radii = [object_info(n).footprint_radius for n in names]
    order = sorted(range(len(names)), key=lambda i: -radii[i])
    placed: list[int] = []
    for i in order:
        for _ in range(tries):
            x = rng.uniform(x_lo, x_hi)
            y = rng.uniform(table.center[1] - table.work_half_width, table.center[1] + table.work_half_width)
            if not table.reachable(x, y):
                continue
            if all(math.hypot(x - out[j, 0], y - out[j, 1]) >= radii[i] + radii[j] + clearance for j in placed):
                out[i] = (x, y, rng.uniform(-math.pi, math.pi))
                placed.append(i)
                break
        else:
            return None
    return out
