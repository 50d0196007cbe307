"""The ten YCB objects fetch-tidy knows: sizes, masses, colours and class ids.

Sizes are the axis-aligned extents of each object standing in its natural
resting pose, measured from the YCB meshes, in the body frame fetch-tidy uses
everywhere: origin at the centre of the object's footprint on the table, z up.
Masses are the published YCB masses. Colours are the two dominant colours of
each object's texture, used by the procedural stand-ins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fetch_tidy.errors import UnknownNameError

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class GraspSpot:
    """Where a top-down grasp of an object that cannot be held at its centre closes, in its body frame.

    Attributes:
        x / y: the spot, metres from the footprint centre.
        top: height of the part's top there, metres.
        width: the part's width between the fingers, metres.
        across: direction the fingers close along, radians from the body's x axis.
    """

    x: float
    y: float
    top: float
    width: float
    across: float


@dataclass(frozen=True)
class ObjectInfo:
    """What fetch-tidy knows about one YCB object class.

    Attributes:
        name: YCB name, e.g. ``"005_tomato_soup_can"``.
        class_id: 0-based index of the class in :data:`OBJECT_NAMES`.
        shape: coarse shape used by the stand-ins: ``cylinder``, ``box``, ``bottle`` or ``drill``.
        half_extents: (x, y) half sizes of the footprint, metres.
        height: metres.
        mass: kilograms.
        colors: (primary, secondary) RGB in [0, 1].
        symmetric: True when the object looks the same under any yaw (cans), so yaw errors are ignored.
        grasp_spot: for an object held off its centre (the drill, by its handle), where; else None.
    """

    name: str
    class_id: int
    shape: str
    half_extents: tuple[float, float]
    height: float
    mass: float
    colors: tuple[RGB, RGB]
    symmetric: bool
    grasp_spot: GraspSpot | None = None

    @property
    def concave(self) -> bool:
        """True for shapes whose convex hull is far from the object (the L of the drill): they
        collide as a few boxes instead (:mod:`fetch_tidy.scene.decompose`)."""
        return self.shape == "drill"

    @property
    def label(self) -> str:
        """Human name without the YCB number, e.g. ``"tomato soup can"``."""
        return self.name.split("_", 1)[1].replace("_", " ")

    def yaw_error(self, yaw: float, goal: float) -> float | None:
        """Heading error (radians, >= 0) of the object at ``yaw`` against ``goal``; None for
        symmetric objects. A box-like footprint is the same after half a turn, so errors are
        measured modulo pi: a mask (real or imagined) cannot tell the two apart."""
        if self.symmetric:
            return None
        return abs(math.remainder(yaw - goal, math.pi))

    @property
    def footprint_radius(self) -> float:
        """Radius of the circle around the footprint, metres."""
        hx, hy = self.half_extents
        return float((hx * hx + hy * hy) ** 0.5) if self.shape != "cylinder" else hx


_ROWS = (
    # name, shape, (hx, hy), height, mass, primary colour, secondary colour, symmetric
    ("002_master_chef_can", "cylinder", (0.051, 0.051), 0.140, 0.414, (0.16, 0.25, 0.66), (0.52, 0.55, 0.57), True),
    ("003_cracker_box", "box", (0.036, 0.082), 0.212, 0.411, (0.57, 0.08, 0.08), (0.71, 0.48, 0.25), False),
    ("004_sugar_box", "box", (0.0235, 0.0465), 0.176, 0.514, (0.78, 0.74, 0.10), (0.73, 0.73, 0.72), False),
    ("005_tomato_soup_can", "cylinder", (0.034, 0.034), 0.101, 0.349, (0.38, 0.13, 0.13), (0.72, 0.72, 0.69), True),
    ("006_mustard_bottle", "bottle", (0.0485, 0.0335), 0.191, 0.603, (0.82, 0.69, 0.18), (0.39, 0.28, 0.24), False),
    ("007_tuna_fish_can", "cylinder", (0.043, 0.043), 0.033, 0.171, (0.29, 0.35, 0.48), (0.59, 0.63, 0.64), True),
    ("008_pudding_box", "box", (0.045, 0.0565), 0.040, 0.187, (0.27, 0.16, 0.14), (0.72, 0.73, 0.70), False),
    ("009_gelatin_box", "box", (0.037, 0.0455), 0.031, 0.097, (0.64, 0.16, 0.15), (0.73, 0.73, 0.71), False),
    ("010_potted_meat_can", "box", (0.051, 0.029), 0.083, 0.370, (0.12, 0.15, 0.28), (0.64, 0.59, 0.35), False),
    ("035_power_drill", "drill", (0.092, 0.0935), 0.057, 0.895, (0.73, 0.22, 0.08), (0.10, 0.09, 0.08), False),
)

#: Grasp spots of the objects not held at their centre, measured on the YCB meshes: the drill,
#: lying flat, by its handle below the barrel (its collision boxes there are at most 7 cm wide across x).
_GRASP_SPOTS = {"035_power_drill": GraspSpot(x=0.030, y=-0.015, top=0.043, width=0.070, across=0.0)}

#: The ten object names, in class-id order.
OBJECT_NAMES: tuple[str, ...] = tuple(r[0] for r in _ROWS)

#: Segmentation class ids: background, table, robot, then object class ``k`` is ``SEG_FIRST_OBJECT + k``
#: (catalogue order); instance ids: background, table, robot, then ``SEG_FIRST_OBJECT + slot``.
SEG_BACKGROUND, SEG_TABLE, SEG_ROBOT, SEG_FIRST_OBJECT = 0, 1, 2, 3
#: Number of semantic classes (background, table, robot and the ten objects).
NUM_SEG_CLASSES = SEG_FIRST_OBJECT + len(OBJECT_NAMES)

CATALOG: dict[str, ObjectInfo] = {
    row[0]: ObjectInfo(row[0], i, row[1], row[2], row[3], row[4], (row[5], row[6]), row[7], _GRASP_SPOTS.get(row[0]))
    for i, row in enumerate(_ROWS)
}


def object_info(name: str) -> ObjectInfo:
    """Return the :class:`ObjectInfo` of ``name``; raise with the allowed names if unknown."""
    try:
        return CATALOG[name]
    except KeyError:
        raise UnknownNameError(f"unknown object {name!r}; known objects: {', '.join(OBJECT_NAMES)}") from None


def validate_names(names: tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """Check every name is known and return them as a tuple."""
    for n in names:
        object_info(n)
    if not names:
        raise UnknownNameError(f"no objects given; choose from: {', '.join(OBJECT_NAMES)}")
    return tuple(names)
