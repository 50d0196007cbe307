"""Imagined goals read as the robot reads them, and judged: is the table they show tidy, and is it
the env's own tidy table?

The imagined-goal agent reads one target (x, y, yaw) per object from the imagined tidy mask
(:func:`~fetch_tidy.perception.matching.goal_targets`: the silhouettes of the object models, seen
by the camera the scene was rendered with, re-counted toward the table's objects). This does the
same offline, on a dataset's scenes, and judges the targets twice:

* ``goal_tidy``: the rule-free judge (:func:`~fetch_tidy.judges.tidiness.judge_tidiness`) holds the
  objects standing at their targets to what makes any arrangement tidy, whatever its rule; the
  measure of a style learned from examples, which has no rule to compare with;
* ``goal_at_canonical``: the arrangement judge (:func:`~fetch_tidy.judges.arrangement.judge_arrangement`)
  holds the true tidy poses to the targets (3 cm, 15 degrees, objects of one class alike): the
  closed loop's own success criterion, with perfect execution.

The reading is at the mask's size: the agent reads a learned goal at its goal size (256x192 by
default), here the goal is read at the size the imaginer gives (the model's, 128x96), where a
flat box's heading is harder to tell, so ``goal_at_canonical`` is a lower bound on what the agent
reads.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from fetch_tidy.judges.arrangement import judge_arrangement
from fetch_tidy.judges.tidiness import judge_tidiness
from fetch_tidy.perception.camera import Camera
from fetch_tidy.perception.geometric import GeometricEstimator
from fetch_tidy.perception.matching import assign_targets, goal_targets
from fetch_tidy.scene.catalog import OBJECT_NAMES
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import TidyStyle


class GoalReading:
    """Reads and judges the imagined goals of one dataset's scenes.

    Args:
        shapes: object model points per class (:func:`~fetch_tidy.perception.geometric.model_shapes`
            of the dataset's object set).
        areas: typical visible area per class id at the model's image size, pixels.
        size: (width, height) of the dataset's images (the size its camera intrinsics are for).
        style: the dataset's tidy style (where a missing target is added beside its group).
        table: the table (default: the env's).
    """

    def __init__(
        self,
        shapes: Mapping[str, npt.NDArray[np.float64]],
        areas: Mapping[int, float],
        size: tuple[int, int],
        style: str,
        table: Table | None = None,
    ) -> None:
        self.shapes = dict(shapes)
        self.areas = dict(areas)
        self.size = (int(size[0]), int(size[1]))
        self.table = table or Table()
        self.style = TidyStyle(arrangement=style)

    def judge(
        self,
        mask: npt.NDArray[np.integer],
        classes: npt.ArrayLike,
        poses: npt.ArrayLike,
        K: Any,
        T: Any,
        headings: Mapping[str, float] | None = None,
    ) -> tuple[bool, bool]:
        """(goal_tidy, goal_at_canonical) of one imagined tidy mask (H, W) of a scene whose objects
        are ``classes`` (slot class indices, -1 empty) with true tidy ``poses`` (slots, 7), seen by
        the camera of intrinsics ``K`` (at the dataset's size) and world-to-camera ``T``; the
        goal's ``headings`` (:attr:`~fetch_tidy.imagine.imaginer.ImaginedGoal.headings`) are
        read as the robot reads them."""
        cls = np.asarray(classes)
        keep = cls >= 0
        names = [OBJECT_NAMES[int(c)] for c in cls[keep]]
        truth = np.asarray(poses, dtype=np.float64)[keep]
        h, w = mask.shape
        cam = Camera(np.asarray(K, np.float64), np.asarray(T, np.float64), self.size)
        estimator = GeometricEstimator(cam, self.table.height, self.areas, self.shapes).at_size(w, h)
        targets = goal_targets(mask, estimator, self.table, dict(Counter(names)), self.style, headings=headings)
        goals = assign_targets(names, truth[:, :2], targets)
        if np.isnan(goals).any():  # an object without a target: the goal does not tidy it
            return False, False
        standing = self.table.standing(goals)
        tidy = judge_tidiness(names, standing, self.table).tidy
        at_canonical = judge_arrangement(names, truth, goals, self.table).success
        return bool(tidy), bool(at_canonical)
