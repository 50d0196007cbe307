"""From an imagined goal image to one target pose per current object, every repair recorded.

An imagined goal need not hold exactly the objects on the table (the learned arrangers add and
drop objects). :func:`goal_targets` reads the targets of the goal's semantic mask with the objects
known to be there (counted in the current scene):

* a blob that holds more objects than its area says is **split** (merged neighbours);
* targets of a class the table lacks, or beyond its count, are **dropped**;
* a class still short gets its missing objects **added** in a free spot beside its group (or
  beside the arrangement, when the goal holds none of that class).

:func:`assign_targets` then gives each current object a target of its class: the assignment with
the least summed distance (Hungarian, per class).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from fetch_tidy.assignment import match_within_classes
from fetch_tidy.counting import split_blob
from fetch_tidy.perception.estimators import EstimatorEntry, GoalView
from fetch_tidy.perception.geometric import Blob, GeometricEstimator, ObjectEstimate, with_counts
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.footprint import footprints_overlap
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import TidyStyle, oriented_extents


@dataclass
class GoalTargets:
    """Targets read from a goal image.

    Attributes:
        names / poses: one target (x, y, yaw) per object, (k, 3), as many per class as the table holds.
        found: objects per class the goal image itself held (by blob area).
        fixes: what was done to make the targets match the table, in words.
    """

    names: list[str]
    poses: npt.NDArray[np.float64]
    found: dict[str, int]
    fixes: list[str] = field(default_factory=list)

    @property
    def count_consistent(self) -> bool:
        """The goal image held exactly the table's objects (no repair was needed)."""
        return not self.fixes


def goal_targets(
    mask: npt.NDArray[np.integer],
    estimator: GeometricEstimator,
    table: Table,
    counts: dict[str, int],
    style: TidyStyle = TidyStyle(),
    square: bool = True,
    headings: Mapping[str, float] | None = None,
) -> GoalTargets:
    """Targets for the objects ``counts`` (class -> number on the table) from the goal mask ``mask``.

    With ``square``, each target's heading is turned to the table axis (0 or 90 degrees) whose
    silhouette fits its blob better: a tidy table is squared to its edges, and a heading read from
    a blob of a few pixels is only good to some 10 degrees. A class in ``headings`` (name -> yaw:
    the heading the style's examples give it, :attr:`ImaginedGoal.headings`) takes that heading
    instead: a nearly square box of a few pixels fits a quarter turn of itself about as well."""
    blobs = estimator.find_blobs(mask)
    found: Counter[str] = Counter()
    for b in blobs:
        found[b.name] += b.by_area
    known = {name: counts.get(name, 0) for name in set(counts) | set(found)}
    fixed = with_counts(blobs, known)
    fixes = []
    for name in sorted(known):
        mine = [b for b in blobs if b.name == name]
        kept = [b for b in fixed if b.name == name]
        split = sum(max(0, b.objects - b.by_area) for b in kept)
        if split:
            fixes.append(f"split blobs of {name} into {split} more object(s)")
        dropped = sum(b.by_area for b in mine) + split - sum(b.objects for b in kept)
        if dropped:
            fixes.append(f"dropped {dropped} extra {name} target(s)")
    estimates = estimator.fit_blobs(fixed)
    names = [e.name for e in estimates]
    poses = [np.array(e.pose, dtype=np.float64) for e in estimates]
    taught = dict(headings or {})
    for k, part in enumerate(_parts(fixed)):
        if names[k] in taught:
            poses[k][2] = taught[names[k]]
        elif square:
            poses[k] = _squared(estimator, names[k], poses[k], part)
    _add_missing(names, poses, known, table, style, fixes)
    return GoalTargets(names, np.array(poses).reshape(-1, 3), dict(found), fixes)


def targets_from_estimates(
    estimates: Sequence[ObjectEstimate],
    table: Table,
    counts: dict[str, int],
    style: TidyStyle = TidyStyle(),
    square: bool = True,
) -> GoalTargets:
    """Targets for the objects ``counts`` from poses already estimated in a goal image (e.g. by the
    DOPE-style estimator): per class the best-scored ones up to the count (extras **dropped**),
    missing ones **added** beside their group; with ``square``, headings to the nearest table axis."""
    found = Counter(e.name for e in estimates)
    fixes: list[str] = []
    names: list[str] = []
    poses: list[npt.NDArray[np.float64]] = []
    for name in sorted(set(found) | set(counts)):
        mine = sorted((e for e in estimates if e.name == name), key=lambda e: -e.iou)
        keep = mine[: counts.get(name, 0)]
        if len(mine) > len(keep):
            fixes.append(f"dropped {len(mine) - len(keep)} extra {name} target(s)")
        for e in keep:
            pose = np.asarray(e.pose, dtype=np.float64).copy()
            if square and not object_info(name).symmetric:
                pose[2] = round(pose[2] / (np.pi / 2)) * (np.pi / 2)
            names.append(name)
            poses.append(pose)
    _add_missing(names, poses, counts, table, style, fixes)
    return GoalTargets(names, np.array(poses).reshape(-1, 3), dict(found), fixes)


def _add_missing(
    names: list[str],
    poses: list[npt.NDArray[np.float64]],
    counts: dict[str, int],
    table: Table,
    style: TidyStyle,
    fixes: list[str],
) -> None:
    """Add each object ``counts`` has and ``names`` lacks in a free spot beside its group (in place)."""
    for name in sorted(counts):
        for _ in range(counts[name] - names.count(name)):
            spot = free_spot(name, names, poses, table, style)
            if spot is None:
                fixes.append(f"no free spot for a missing {name}; it stays where it is")
                continue
            fixes.append(f"added a missing {name} at ({spot[0]:.2f}, {spot[1]:.2f}) beside its group")
            names.append(name)
            poses.append(spot)


def _parts(blobs: list[Blob]) -> list[npt.NDArray[np.bool_]]:
    """The pixels each fitted object was fitted to, in :meth:`GeometricEstimator.fit_blobs` order."""
    return [part for b in blobs for part in split_blob(b.pixels, b.objects)]


def _squared(
    estimator: GeometricEstimator, name: str, pose: npt.NDArray[np.float64], pixels: npt.NDArray[np.bool_]
) -> npt.NDArray[np.float64]:
    """``pose`` turned to the table axis (0 or pi/2) whose silhouette fits ``pixels`` better."""
    if object_info(name).symmetric:
        return pose
    options = [np.array([pose[0], pose[1], yaw]) for yaw in (0.0, np.pi / 2)]
    return max(options, key=lambda p: estimator.iou(name, p, pixels))


def free_spot(
    name: str,
    names: Sequence[str],
    poses: Sequence[npt.NDArray[np.float64]],
    table: Table,
    style: TidyStyle = TidyStyle(),
) -> npt.NDArray[np.float64] | None:
    """A free (x, y, yaw) for one more ``name`` beside the targets of its class (beside all the
    targets when it has none): next to a member along each table axis, on the reachable table, not
    within ``style.gap`` of any target; the one nearest its group's centre. None if there is none."""
    yaw, ext_x, ext_y = oriented_extents(name)
    group = [p for n, p in zip(names, poses, strict=True) if n == name]
    anchors = group or list(poses)
    gap = style.gap if group else style.group_gap
    if not anchors:
        c = table.center
        return np.array([c[0], c[1], yaw])
    heading = float(group[0][2]) if group else yaw
    candidates = []
    for a, a_name in ((p, n) for n, p in zip(names, poses, strict=True) if (n == name) or not group):
        _, ax, ay = oriented_extents(a_name)
        for dx, dy in ((0, 1), (0, -1), (1, 0), (-1, 0)):
            step = (ax + ext_x) / 2 + gap if dx else (ay + ext_y) / 2 + gap
            candidates.append(np.array([a[0] + dx * step, a[1] + dy * step, heading]))
    centre = np.mean([p[:2] for p in anchors], axis=0)
    ok = [
        c
        for c in candidates
        if table.reachable(c[0], c[1])
        and table.covers(c[0], c[1])
        and not any(
            footprints_overlap(name, tuple(c), n, tuple(p), style.gap - 0.005)
            for n, p in zip(names, poses, strict=True)
        )
    ]
    if not ok:
        return None
    return min(ok, key=lambda c: float(np.linalg.norm(c[:2] - centre)))


def assign_targets(names: Sequence[str], positions: npt.ArrayLike, targets: GoalTargets) -> npt.NDArray[np.float64]:
    """Target (x, y, yaw) per current object (n, 3): within each class the assignment of least summed
    distance. Objects left without a target (none could be placed) keep NaN."""
    out = np.full((len(names), 3), np.nan)
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    for m in match_within_classes(names, pos, targets.names, targets.poses[:, :2]):
        out[m.i] = targets.poses[m.j]
    return out


class GeometricTargets:
    """Fits each object's model to its blob of the imagined mask (the geometric estimator)."""

    def read(self, view: GoalView) -> GoalTargets:
        goal = view.goal  # an imaginer of another package may give a goal without headings
        headings = getattr(goal, "headings", None)
        return goal_targets(goal.tidy_mask, view.geometric, view.table, view.counts, view.style, headings=headings)


#: Its registration (:data:`~fetch_tidy.perception.estimators.ESTIMATORS`).
GEOMETRIC = EstimatorEntry(lambda weights: GeometricTargets())
