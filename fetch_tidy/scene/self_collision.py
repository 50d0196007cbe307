"""Primitive shapes through which the Fetch's links collide with each other in simulation.

A link touches the world (table, objects) with its convex mesh hull, as before, and the other
links through one primitive fitted inside that hull (:data:`SHAPES`): the largest capsule,
upright cylinder or box that stays within the hull grown by :data:`FIT_TOLERANCE`. The fingers are
boxes already and serve as their own shapes. MuJoCo collides primitives in closed form or with
cheap support functions; pairs of mesh hulls near each other (the tucked arm in front of the
torso and above the base) were two thirds of a settled step's collision time.

What it means: the links still cannot pass through each other, but as the shapes sit inside the
hulls, two links touch only once their hulls overlap (by up to a few centimetres where a hull
is much fuller than its shape; ``studies/self_collision_check.py`` measures it). Planning is
unchanged: the planner's collision checker (:mod:`fetch_tidy.motion.collision`) switches the
shapes off and checks the hulls themselves.

:data:`SHAPES` is read from ``self_shapes.json`` beside this module, which
``python -m fetch_tidy.scene.self_collision`` writes from gymnasium-robotics' Fetch meshes; a
test checks that every shape still lies inside its link's hull.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import numpy.typing as npt

from fetch_tidy import atomic
from fetch_tidy import constants as C
from fetch_tidy.errors import ConfigError
from fetch_tidy.geometry import quat_mat
from fetch_tidy.scene.geom_points import body_points

#: Contact bits. The table and objects are type 1, affinity 1 (MuJoCo's default). A link's hull:
#: type 1, affinity 0 (it touches the world, never another hull). A self shape: type and affinity
#: 2 (it touches only other self shapes). A finger (a box): type 1 | 2, affinity 2 (the world and
#: the self shapes).
HULL_TYPE, HULL_AFFINITY = 1, 0
SHAPE_TYPE, SHAPE_AFFINITY = 2, 2
FINGER_TYPE, FINGER_AFFINITY = 3, 2
_TYPES = {
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "box": mujoco.mjtGeom.mjGEOM_BOX,
}
#: Name prefix of the self shapes' geoms.
PREFIX = "self/"
#: Drawn in MuJoCo's geom group 3 (hidden by default; switch the group on in a viewer to see them).
GROUP = 3
#: How far (metres) a shape may stand outside its link's hull.
FIT_TOLERANCE = 0.003


@dataclass(frozen=True)
class SelfShape:
    """One link's shape in the link's body frame, as MuJoCo describes a geom: a capsule or
    cylinder (``size``: radius, half length along its z axis) or a box (``size``: half sizes)."""

    body: str
    kind: str  # "capsule" | "cylinder" | "box"
    pos: tuple[float, ...]  # 3 values
    quat: tuple[float, ...]  # 4 values, w first
    size: tuple[float, ...]  # 3 values

    def frame(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """The shape's centre and rotation matrix (columns: its axes) in the body frame."""
        return np.asarray(self.pos, np.float64), quat_mat(self.quat)


#: The shapes' file, written by ``python -m fetch_tidy.scene.self_collision`` from
#: gymnasium-robotics' Fetch meshes: per link its shape and the share of its hull it fills.
SHAPES_FILE = Path(__file__).with_name("self_shapes.json")


def load_shapes(path: Path = SHAPES_FILE) -> tuple[SelfShape, ...]:
    """The shapes of ``path`` (a clear error if it is not a shapes file)."""
    data = atomic.read_json(path, "reinstall fetch-tidy, or rerun python -m fetch_tidy.scene.self_collision")
    try:
        shapes = tuple(
            SelfShape(str(e["body"]), str(e["kind"]), tuple(e["pos"]), tuple(e["quat"]), tuple(e["size"]))
            for e in data["shapes"]
        )
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"{path}: not a self-collision shapes file ({exc!r})") from exc
    for sh in shapes:
        if sh.kind not in _TYPES or (len(sh.pos), len(sh.quat), len(sh.size)) != (3, 4, 3):
            raise ConfigError(f"{path}: bad shape {sh}; kinds: {', '.join(_TYPES)}; pos 3, quat 4, size 3 values")
    return shapes


SHAPES: tuple[SelfShape, ...] = load_shapes()


def add_self_shapes(spec: mujoco.MjSpec, shapes: tuple[SelfShape, ...] = SHAPES) -> None:
    """Give every robot link its self shape and set the contact bits above (the robot's bodies
    carry explicit inertials, so the massless shapes change no dynamics)."""
    fingers = set(C.FINGER_BODIES)
    for body in spec.bodies:
        if not body.name.startswith(C.PREFIX):
            continue
        for g in body.geoms:
            if g.contype or g.conaffinity:
                finger = body.name in fingers and g.type == mujoco.mjtGeom.mjGEOM_BOX
                g.contype, g.conaffinity = (FINGER_TYPE, FINGER_AFFINITY) if finger else (HULL_TYPE, HULL_AFFINITY)
    for s in shapes:
        g = spec.body(s.body).add_geom()
        g.name = PREFIX + s.body
        g.group = GROUP
        g.contype, g.conaffinity = SHAPE_TYPE, SHAPE_AFFINITY
        g.density = 0.0
        g.rgba = [0.9, 0.5, 0.1, 0.5]
        g.type = _TYPES[s.kind]
        g.pos, g.quat, g.size = list(s.pos), list(s.quat), list(s.size)


def is_self_shape(model: mujoco.MjModel) -> npt.NDArray[np.bool_]:
    """Per geom: whether it is a self shape."""
    return np.array([model.geom(g).name.startswith(PREFIX) for g in range(model.ngeom)], bool)


# ----------------------------------------------------------------------------- fitting


def link_hull_points(model: mujoco.MjModel, body: int) -> npt.NDArray[np.float64] | None:
    """Vertices (N, 3), in the body frame, of a link's colliding mesh geoms (None if it has none)."""
    meshes = [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == body
        and (model.geom_contype[g] or model.geom_conaffinity[g])
        and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
        and not model.geom(g).name.startswith(PREFIX)
    ]
    return body_points(model, meshes) if meshes else None


def shape_outside(planes: npt.NDArray[np.float64], shape: SelfShape) -> float:
    """How far (metres) ``shape`` reaches outside the hull with facets ``planes`` (n . x + d <= 0,
    unit n); negative when it lies inside."""
    n, d = planes[:, :3], planes[:, 3]
    centre, rot = shape.frame()
    local = n @ rot  # each facet's normal in the shape's axes
    reach = n @ centre + d
    if shape.kind == "box":
        return float((reach + np.abs(local) @ np.asarray(shape.size)).max())
    radius, half = shape.size[0], shape.size[1]
    along = half * np.abs(local[:, 2])
    if shape.kind == "capsule":
        return float((reach + along + radius).max())
    # A disc's farthest point along n: its centre plus radius times n's part across the axis.
    return float((reach + along + radius * np.linalg.norm(local[:, :2], axis=1)).max())


def _chebyshev(planes: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], float]:
    """Centre and radius of the largest ball inside the facets (n . x + d <= 0)."""
    from scipy.optimize import linprog

    n, d = planes[:, :3], planes[:, 3]
    res = linprog(
        [0, 0, 0, -1], A_ub=np.hstack([n, np.ones((len(n), 1))]), b_ub=-d, bounds=[(None, None)] * 3 + [(0, None)]
    )
    return res.x[:3], float(res.x[3])


def _quat_z_to(axis: npt.NDArray[np.float64]) -> tuple[float, ...]:
    """A rotation taking the z axis to ``axis`` (unit)."""
    q = np.zeros(4)
    mujoco.mju_quatZ2Vec(q, np.asarray(axis, np.float64))
    return tuple(float(x) for x in q)


def _fit_capsule(planes: npt.NDArray[np.float64], tol: float) -> tuple[float, SelfShape | None]:
    """The largest-volume capsule inside the hull grown by ``tol``: for each radius r, the longest
    segment in the hull shrunk by r - tol (its polytope's diameter)."""
    from scipy.spatial import HalfspaceIntersection

    _, inner = _chebyshev(planes)
    best: tuple[float, SelfShape | None] = (0.0, None)
    for r in np.linspace(0.3 * inner, 0.999 * (inner + tol), 40):
        shrunk = planes.copy()
        shrunk[:, 3] += r - tol
        centre, room = _chebyshev(shrunk)
        if room <= 1e-6:
            continue
        v = HalfspaceIntersection(shrunk, centre).intersections
        dist = np.linalg.norm(v[:, None] - v[None], axis=-1)
        i, j = np.unravel_index(int(dist.argmax()), dist.shape)
        length = float(dist[i, j])
        vol = np.pi * r**2 * length + 4.0 / 3.0 * np.pi * r**3
        if vol > best[0] and length > 1e-6:
            axis = (v[j] - v[i]) / length
            pos = tuple(float(x) for x in (v[i] + v[j]) / 2)
            best = (vol, SelfShape("", "capsule", pos, _quat_z_to(axis), (float(r), length / 2, 0.0)))
    return best


def _fit_cylinder(planes: npt.NDArray[np.float64], tol: float) -> tuple[float, SelfShape | None]:
    """The largest-volume cylinder along the body's z axis inside the hull grown by ``tol``: for
    each radius, a linear program for its centre and the longest z range."""
    from scipy.optimize import linprog

    n, d = planes[:, :3], planes[:, 3]
    across = np.linalg.norm(n[:, :2], axis=1)
    _, inner = _chebyshev(planes)
    best: tuple[float, SelfShape | None] = (0.0, None)
    for r in np.linspace(0.3 * inner, 2.0 * inner, 40):
        # Variables cx, cy, z0, z1: each facet holds both end discs; maximise z1 - z0.
        rows = np.concatenate(
            [np.column_stack([n[:, :2], n[:, 2], 0 * n[:, 2]]), np.column_stack([n[:, :2], 0 * n[:, 2], n[:, 2]])]
        )
        rhs = np.concatenate([tol - d - r * across] * 2)
        rows = np.vstack([rows, [0.0, 0.0, 1.0, -1.0]])
        res = linprog([0, 0, 1, -1], A_ub=rows, b_ub=np.append(rhs, 0.0), bounds=[(None, None)] * 4)
        if res.status != 0:
            continue
        cx, cy, z0, z1 = res.x
        vol = np.pi * r**2 * (z1 - z0)
        if vol > best[0]:
            pos = (float(cx), float(cy), float((z0 + z1) / 2))
            best = (vol, SelfShape("", "cylinder", pos, (1.0, 0.0, 0.0, 0.0), (float(r), float((z1 - z0) / 2), 0.0)))
    return best


def _fit_box(
    planes: npt.NDArray[np.float64], pts: npt.NDArray[np.float64], tol: float
) -> tuple[float, SelfShape | None]:
    """The largest-volume box along the hull's principal axes inside the hull grown by ``tol``
    (maximising the sum of the half sizes' logarithms, a concave objective, under linear bounds)."""
    from scipy.optimize import minimize

    _, _, axes = np.linalg.svd(pts - pts.mean(0), full_matrices=False)
    if np.linalg.det(axes) < 0:
        axes[2] *= -1
    n, d = planes[:, :3], planes[:, 3]
    spread = np.abs(n @ axes.T)
    centre, inner = _chebyshev(planes)
    res = minimize(
        lambda x: -np.sum(np.log(x[3:])),
        np.concatenate([centre, [inner / 2] * 3]),
        constraints=[{"type": "ineq", "fun": lambda x: tol - d - n @ x[:3] - spread @ x[3:]}],
        bounds=[(None, None)] * 3 + [(1e-4, None)] * 3,
        method="SLSQP",
    )
    half = res.x[3:]
    if not res.success or (tol - d - n @ res.x[:3] - spread @ half).min() < -1e-6:
        return (0.0, None)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, axes.T.ravel())
    shape = SelfShape(
        "", "box", tuple(float(x) for x in res.x[:3]), tuple(float(x) for x in quat), tuple(float(x) for x in half)
    )
    return 8.0 * float(np.prod(half)), shape


def fit_shapes(model: mujoco.MjModel, tol: float = FIT_TOLERANCE) -> list[tuple[SelfShape, float]]:
    """Each robot link's shape (the largest of a capsule, an upright cylinder and a box) and the
    share of its hull's volume it fills."""
    from scipy.spatial import ConvexHull

    out = []
    for b in range(model.nbody):
        name = model.body(b).name
        pts = link_hull_points(model, b) if name.startswith(C.PREFIX) else None
        if pts is None:
            continue
        hull = ConvexHull(pts)
        planes = hull.equations
        vol, shape = max(
            _fit_capsule(planes, tol), _fit_cylinder(planes, tol), _fit_box(planes, pts, tol), key=lambda t: t[0]
        )
        assert shape is not None
        # Rounded to 0.1 mm (sizes down), which keeps each shape within 0.2 mm of the fit.
        rounded = SelfShape(
            name,
            shape.kind,
            tuple(round(x, 4) for x in shape.pos),
            tuple(round(x, 5) for x in shape.quat),
            tuple(max(0.0, round(x - 1e-4, 4)) if x else 0.0 for x in shape.size),
        )
        out.append((rounded, vol / hull.volume))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description="Fit the self-collision shapes and write them to their file.")
    p.add_argument("--out", type=Path, default=SHAPES_FILE, help=f"shapes file to write (default {SHAPES_FILE.name})")
    args = p.parse_args()
    from fetch_tidy.scene.fetch_robot import fetch_spec

    model = fetch_spec(self_shapes=False).compile()
    shapes = [
        {"body": s.body, "kind": s.kind, "pos": s.pos, "quat": s.quat, "size": s.size, "hull_filled": round(share, 2)}
        for s, share in fit_shapes(model)
    ]
    atomic.write_json(args.out, {"fit_tolerance_m": FIT_TOLERANCE, "shapes": shapes})
    for e in shapes:
        print(f"{e['body']}: {e['kind']}, fills {e['hull_filled']:.0%} of its hull")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
