"""Task ordering: which object to move next so none is put where another still stands.

Objects are oriented rectangles on the table (their footprints, grown by a
clearance for the fingers). An object may go to its goal once no other object
stands on that goal; when every remaining goal is taken (a cycle, e.g. two
objects that swap places), one blocking object goes to a free buffer spot first.
Objects already at their goal are left alone.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fetch_tidy.errors import SceneError
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.footprint import Pose2, footprint_corners, footprints_overlap, overlaps_along
from fetch_tidy.scene.table import Table


@dataclass(frozen=True)
class Move:
    """One pick-and-place: object index, where it goes (x, y, yaw), and whether that is a buffer spot."""

    index: int
    target: Pose2
    to_buffer: bool


def at_goal(name: str, pose: Pose2, goal: Pose2, pos_tol: float = 0.02, yaw_tol: float = math.radians(10.0)) -> bool:
    """True when ``pose`` is within ``pos_tol`` metres and ``yaw_tol`` (ignored for symmetric objects) of ``goal``."""
    if math.hypot(pose[0] - goal[0], pose[1] - goal[1]) > pos_tol:
        return False
    err = object_info(name).yaw_error(pose[2], goal[2])
    return err is None or err <= yaw_tol


def _blocked(i: int, names: Sequence[str], poses: Sequence[Pose2], goals: Sequence[Pose2], clearance: float) -> bool:
    return any(
        j != i and footprints_overlap(names[i], goals[i], names[j], poses[j], clearance) for j in range(len(names))
    )


def buffer_spot(
    i: int,
    names: Sequence[str],
    poses: Sequence[Pose2],
    goals: Sequence[Pose2],
    table: Table,
    clearance: float,
    step: float = 0.02,
    keep_clear: Sequence[int] | None = None,
) -> Pose2 | None:
    """A reachable spot for object ``i`` that overlaps no goal and no other object, nearest to where it stands.

    ``keep_clear`` narrows "no goal" to the goals of those objects (None: every goal).

    The spot keeps ``clearance`` plus a 2 cm margin from goals and objects, so that a move
    landing a few millimetres off still frees the goal it was meant to free, and it is at
    least 3 cm from the object's current place (a move that changes something). The object
    keeps its heading where a spot is free; only where none is, it is turned a quarter turn, then
    squared to the table: a long object fits along a strip where it does not fit across, and
    a drill (19 cm square) stood at 45 degrees takes 26 cm, squared 19.
    """
    clearance = clearance + 0.02
    x0, x1 = table.x_range
    y0, y1 = -table.work_half_width + table.center[1], table.work_half_width + table.center[1]
    xs, ys = np.meshgrid(np.arange(x0, x1 + 1e-9, step), np.arange(y0, y1 + 1e-9, step), indexing="ij")
    grid = np.column_stack([xs.ravel(), ys.ravel()])  # every spot of the grid is tested at once
    dist = np.hypot(grid[:, 0] - poses[i][0], grid[:, 1] - poses[i][1])
    near_ok = (dist >= 0.03) & np.array([table.reachable(x, y) for x, y in grid])
    (tx0, tx1), (ty0, ty1) = table.x_range, table.y_range
    for yaw in _headings(poses[i][2]):
        ok = near_ok.copy()
        for cx, cy in footprint_corners(names[i], (0.0, 0.0, yaw)):  # every corner on the usable top
            px, py = grid[:, 0] + cx, grid[:, 1] + cy
            ok &= (tx0 <= px) & (px <= tx1) & (ty0 <= py) & (py <= ty1)
        for j in range(len(names)):
            if keep_clear is None or j in keep_clear:
                ok &= ~overlaps_along(names[i], grid, yaw, names[j], goals[j], clearance)
            if j != i:
                ok &= ~overlaps_along(names[i], grid, yaw, names[j], poses[j], clearance)
        if ok.any():
            m = int(np.flatnonzero(ok)[np.argmin(dist[ok])])  # the first of equals in grid order
            return float(grid[m, 0]), float(grid[m, 1]), yaw
    return None


def _headings(yaw: float) -> list[float]:
    """The headings a buffer spot is tried at: the object's own first."""
    out = [yaw]
    for h in (math.remainder(yaw + math.pi / 2, 2 * math.pi), 0.0, math.pi / 2):
        if all(abs(math.remainder(h - o, math.pi)) > 1e-6 for o in out):
            out.append(h)
    return out


def _farthest_goal(candidates: Sequence[int], goals: Sequence[Pose2]) -> Move:
    """The move of the candidate whose goal is farthest from the robot: the arm then never
    reaches over objects it has just placed."""
    i = max(candidates, key=lambda k: (goals[k][0], -k))
    return Move(i, goals[i], False)


def next_move(
    names: Sequence[str],
    poses: Sequence[Pose2],
    goals: Sequence[Pose2],
    table: Table,
    clearance: float = 0.015,
    done: Sequence[bool] | None = None,
) -> Move | None:
    """The next move toward the goals, or None when every object is at its goal.

    Args:
        names / poses / goals: object classes, current and goal (x, y, yaw), one per object.
        table: where buffer spots may go.
        clearance: free space kept around footprints for the fingers, metres.
        done: objects to count as at their goal regardless of the tolerance check.

    Raises:
        SceneError: a cycle cannot be broken because no buffer spot is free.
    """
    n = len(names)
    finished = [(done is not None and done[i]) or at_goal(names[i], poses[i], goals[i]) for i in range(n)]
    pending = [i for i in range(n) if not finished[i]]
    if not pending:
        return None
    free = [i for i in pending if not _blocked(i, names, poses, goals, clearance)]
    if free:
        return _farthest_goal(free, goals)
    # A cycle: move one object that stands on a pending goal out of the way.
    on_goal = {
        i: {k for k in range(n) if footprints_overlap(names[i], goals[i], names[k], poses[k], clearance)}
        for i in pending
    }
    covered = {j: [i for i in pending if j in on_goal[i]] for j in pending}
    blockers = [j for j in pending if covered[j]]
    for j in blockers:
        spot = buffer_spot(j, names, poses, goals, table, clearance)
        if spot is not None:
            return Move(j, spot, True)
    # None is clear of every goal. A blocker whose move frees another's goal entirely may go to a
    # spot clear only of that goal (and of the finished objects' goals), on a goal still pending:
    # it moves twice, but the freed object goes to its goal next, so the move makes progress.
    for j in [j for j in blockers if any(i != j and on_goal[i] <= {i, j} for i in covered[j])]:
        keep = [i for i in range(n) if finished[i] or i in covered[j]]
        spot = buffer_spot(j, names, poses, goals, table, clearance, keep_clear=keep)
        if spot is not None:
            return Move(j, spot, True)
    if not blockers:
        # Only objects that will not move (at their goal) crowd the goals left. Go where none
        # stands on the goal itself: whether the fingers fit beside them is for the grasp and
        # place checks to say (and, if they do not, for the move loop to clear the way).
        near = [i for i in pending if not _blocked(i, names, poses, goals, 0.0)]
        if near:
            return _farthest_goal(near, goals)
        raise SceneError("every remaining goal is taken by objects that cannot be moved")
    raise SceneError("every remaining goal is taken and no buffer spot is free on the table")


def plan_order(
    names: Sequence[str], poses: Sequence[Pose2], goals: Sequence[Pose2], table: Table, clearance: float = 0.015
) -> list[Move]:
    """The whole sequence of moves, assuming each move puts its object exactly at its target."""
    current = list(poses)
    moves: list[Move] = []
    for _ in range(3 * len(names) + 1):
        move = next_move(names, current, goals, table, clearance)
        if move is None:
            return moves
        moves.append(move)
        current[move.index] = move.target
    raise SceneError("task ordering did not converge")
