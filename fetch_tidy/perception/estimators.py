"""What the imagined-goal agent reads with, by name: the table readers (the objects on the table now,
from the camera's images) and the estimators (a target pose per object, off an imagined goal).

Each is one file defining its entry (:class:`ReaderEntry`, :class:`EstimatorEntry`) plus one line
below (its ``"module:attribute"`` path), or an entry point of the group
``fetch_tidy.table_readers`` / ``fetch_tidy.estimators`` in another package (see :mod:`fetch_tidy.plugins`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt

from fetch_tidy.perception.camera import Camera
from fetch_tidy.perception.geometric import GeometricEstimator, ObjectEstimate
from fetch_tidy.plugins import Registry
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import TidyStyle

if TYPE_CHECKING:  # matching registers an estimator here: imported by name only
    from fetch_tidy.perception.matching import GoalTargets


class TableReading(Protocol):
    """Reads the objects on the table from one view.

    Attributes:
        table: the table it reads.
        image: the geometric estimator of the RGB camera (model silhouettes at the camera's size),
            which the goal's estimators fit the imagined mask with.
    """

    table: Table
    image: GeometricEstimator

    def read(
        self,
        rgb: npt.NDArray[np.uint8],
        depth: npt.NDArray[np.floating] | None = None,
        counts: Mapping[str, int] | None = None,
        resting: bool = True,
    ) -> tuple[npt.NDArray[np.uint8], list[ObjectEstimate]]:
        """(semantic mask, objects) of one view (see :meth:`~fetch_tidy.perception.reader.TableReader.read`)."""
        ...


@dataclass(frozen=True)
class ReaderRequest:
    """What a table reader is made for: the segmenter (RGB -> semantic mask at the RGB camera's
    size), that camera, the table, the typical visible area per class id (pixels), the object
    models (hull points per class) and the depth camera (None: no depth)."""

    segment: Callable[[npt.NDArray[np.uint8]], npt.NDArray[np.uint8]]
    camera: Camera
    table: Table
    areas: Mapping[int, float]
    shapes: Mapping[str, npt.NDArray[np.float64]]
    depth_camera: Camera | None = None


@dataclass(frozen=True)
class ReaderEntry:
    """How to make one table reader from a :class:`ReaderRequest`."""

    make: Callable[[ReaderRequest], TableReading]


@dataclass(frozen=True)
class GoalView:
    """What an estimator may use: the imagined goal, the imaginer that made it, the camera it is seen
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
    """How to make one estimator: ``make(weights)``, with the agent's weights folder (None: the shipped)."""

    make: Callable[[str | Path | None], TargetReader]


TABLE_READERS: Registry[ReaderEntry] = Registry(
    "table reader", group="fetch_tidy.table_readers", entry_type=ReaderEntry
)
TABLE_READERS.register("geometric", "fetch_tidy.perception.reader:GEOMETRIC")

ESTIMATORS: Registry[EstimatorEntry] = Registry("estimator", group="fetch_tidy.estimators", entry_type=EstimatorEntry)
ESTIMATORS.register("geometric", "fetch_tidy.perception.matching:GEOMETRIC")
ESTIMATORS.register("dope", "fetch_tidy.perception.keypoint_estimator:DOPE")
