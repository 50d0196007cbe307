"""How the imagined-goal agent reads a target pose per object off its imagined goal, by name.

A reader is one file defining an :class:`EstimatorEntry` plus one line below, or an entry
point of the group ``fetch_tidy.estimators`` in another package (see :mod:`fetch_tidy.plugins`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from fetch_tidy.errors import ConfigError
from fetch_tidy.perception.camera import Camera
from fetch_tidy.perception.matching import GoalTargets, goal_targets, targets_from_estimates
from fetch_tidy.plugins import Registry
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import TidyStyle


@dataclass(frozen=True)
class GoalView:
    """What a reader may use: the imagined goal, the imaginer that made it, the camera it is seen
    from at the goal's size (which may be larger than the imaginer's own), the geometric estimator
    of that camera (model shapes), the table, how many objects of each class the agent saw, and
    the tidy style asked for."""

    goal: Any
    imaginer: Any
    camera: Camera
    geometric: Any
    table: Table
    counts: dict[str, int]
    style: TidyStyle


class TargetReader(Protocol):
    """Reads the targets of an imagined goal."""

    def read(self, view: GoalView) -> GoalTargets:
        """Target (x, y, yaw) per object of the goal, with what was found and repaired."""
        ...


@dataclass(frozen=True)
class EstimatorEntry:
    """How to make one reader: ``make(weights)``, with the agent's weights folder (None: the shipped)."""

    make: Callable[[str | Path | None], TargetReader]


class GeometricTargets:
    """Fits each object's model to its blob of the imagined mask (the geometric estimator)."""

    def read(self, view: GoalView) -> GoalTargets:
        goal = view.goal  # an imaginer of another package may give a goal without headings
        headings = getattr(goal, "headings", None)
        return goal_targets(goal.tidy_mask, view.geometric, view.table, view.counts, view.style, headings=headings)


class KeypointTargets:
    """The DOPE-style network on the imagined RGB (cuboid corners, EPnP on the table plane)."""

    def __init__(self, weights: str | Path | None) -> None:
        self._weights = weights
        self._net: Any = None  # loaded on first use, kept for later episodes

    def read(self, view: GoalView) -> GoalTargets:
        import cv2
        import torch

        from fetch_tidy.imagine.weights import SHIPPED, load_weights
        from fetch_tidy.perception.keypoint_estimator import KeypointEstimator

        if self._net is None:
            root = SHIPPED if self._weights is None else Path(self._weights)
            self._net, _ = load_weights(root / "keypoints.pt", "keypoints", torch.device("cpu"))
        # The network sees images at the size it learned: a goal drawn larger is scaled down. The
        # RGB and the mask are scaled each on its own: a learned imaginer gives its mask at the
        # agent's goal size and its RGB at the model's.
        w, h = view.imaginer.size
        rgb, mask = view.goal.tidy_rgb, view.goal.tidy_mask
        if rgb.shape[:2] != (h, w):
            rgb = cv2.resize(rgb, (w, h), interpolation=cv2.INTER_AREA)
        if mask.shape[:2] != (h, w):
            mask = cv2.resize(mask, (w, h), interpolation=cv2.INTER_NEAREST)
        camera = view.camera.at_size(w, h)
        estimator = KeypointEstimator(self._net, view.imaginer.segment_rgb, camera, view.table.height)
        found = estimator.estimate(rgb, mask)
        return targets_from_estimates(found, view.table, view.counts, view.style)


def _check(entry: object) -> None:
    if not isinstance(entry, EstimatorEntry):
        raise ConfigError(f"an estimator registration must be an EstimatorEntry, not {type(entry).__name__}")


ESTIMATORS: Registry[EstimatorEntry] = Registry("estimator", group="fetch_tidy.estimators", check=_check)
ESTIMATORS.register("geometric", EstimatorEntry(lambda weights: GeometricTargets()))
ESTIMATORS.register("dope", EstimatorEntry(KeypointTargets))
