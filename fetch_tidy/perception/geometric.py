"""Geometric pose estimation: a semantic mask + the camera model + the known table plane + the
object models -> the position and yaw of each object on the table.

Every object stands upright on the table, so its pose is (x, y, yaw). For each connected
component (blob) of an object class, split into as many objects as its area says (or as a known
count says, :func:`with_counts`), the estimator fits the object's silhouette: the projected convex
hull of the object's model (its mesh vertices when the scene gives them, else its bounding prism: a
box, or a 16-sided prism for cylinders) at a candidate pose is compared with the blob by soft IoU,
over a yaw grid and then a local search in (x, y, yaw). It needs no depth, so it works on imagined
goal images as well as on camera images. Yaw is searched over a full turn; for a box it is only
meaningful modulo half a turn (a mask cannot tell a box from itself turned round).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import cv2
import numpy as np
import numpy.typing as npt
from scipy.optimize import minimize
from scipy.spatial import ConvexHull

from fetch_tidy.counting import components, objects_in, split_blob
from fetch_tidy.perception.camera import Camera, View
from fetch_tidy.scene.builder import Scene
from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT, object_info

Array = npt.NDArray[np.float64]

#: Supersampling of silhouettes: coverage is computed on a grid this much finer than the image,
#: so the fit's objective changes smoothly with the pose instead of in whole-pixel steps.
SUPERSAMPLE = 4
#: A blob takes one more object only while each of its objects would still cover this share of
#: a typical object's area: a blob too small for that is one object, and the class is short.
SPLIT_SHARE = 0.6


@dataclass(frozen=True)
class ObjectEstimate:
    """One object found in a mask: class name, (x, y, yaw) on the table, the silhouette IoU (over
    the pixels not hidden), its blob's size, and the share of its silhouette that was hidden.
    ``standing`` False: an object lying down (read from depth heights), whose pose is only its
    blob's middle and long axis, with no fit (``iou`` 0)."""

    name: str
    pose: Array
    iou: float
    pixels: int
    hidden: float = 0.0
    standing: bool = True


@dataclass(frozen=True)
class Blob:
    """One connected component of a class in a semantic mask and how many objects it holds.

    Attributes:
        name: object class.
        pixels: the component (boolean image).
        by_area: objects its area says it holds (``round(area / typical area)``, at least 1).
        objects: objects it is taken to hold (``by_area`` unless known counts changed it).
        typical: the area of one object of its class there, pixels.
    """

    name: str
    pixels: npt.NDArray[np.bool_]
    by_area: int
    objects: int
    typical: float


def prism(name: str) -> Array:
    """Corners (N, 3) of the object's bounding prism in its body frame (footprint centre, on the table)."""
    info = object_info(name)
    hx, hy = info.half_extents
    if info.shape == "cylinder":
        a = np.linspace(0, 2 * math.pi, 16, endpoint=False)
        base = np.stack([hx * np.cos(a), hx * np.sin(a)], 1)
    else:
        base = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return np.vstack(
        [np.column_stack([base, np.zeros(len(base))]), np.column_stack([base, np.full(len(base), info.height)])]
    )


def model_shapes(scene: Scene) -> dict[str, Array]:
    """The convex-hull vertices (N, 3) of every object class of a scene, in its body frame."""
    out = {}
    for name in scene.classes:
        pts = scene.class_points(name)
        out[name] = pts[ConvexHull(pts).vertices]
    return out


@dataclass(frozen=True)
class GeometricEstimator:
    """Reads object poses from semantic masks seen (or imagined) by one camera.

    Attributes:
        cam: the view (a :class:`~fetch_tidy.perception.camera.Camera`, or a top-down grid).
        table_height: height of the table top, metres.
        areas: typical visible area per class id, pixels (e.g. the segmenter's table); classes
            missing from it use the area of their silhouette where the blob is.
        shapes: object model points per class (:func:`model_shapes`); classes missing from it
            use their bounding prism.
        min_area: smaller blobs are noise, pixels.
    """

    cam: View
    table_height: float
    areas: Mapping[int, float] = field(default_factory=dict)
    shapes: Mapping[str, Array] = field(default_factory=dict)
    min_area: int = 6

    def at_size(self, width: int, height: int) -> GeometricEstimator:
        """The same estimator for the same camera rendered at ``width`` x ``height`` (its typical
        areas scaled with the image); ``cam`` must be a :class:`~fetch_tidy.perception.camera.Camera`."""
        cam = self.cam
        assert isinstance(cam, Camera), "only a camera view can be resized"
        w, h = cam.size
        if (width, height) == (w, h):
            return self
        scale = (width * height) / (w * h)
        areas = {c: a * scale for c, a in self.areas.items()}
        return GeometricEstimator(cam.at_size(width, height), self.table_height, areas, self.shapes, self.min_area)

    def points(self, name: str, pose: npt.ArrayLike) -> Array:
        """World points (N, 3) of the object ``name`` standing at ``pose`` (x, y, yaw) on the table."""
        x, y, yaw = np.asarray(pose, dtype=np.float64)[:3]
        local = self.shapes.get(name)
        if local is None:
            local = prism(name)
        c, s = math.cos(yaw), math.sin(yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return local @ rot.T + (x, y, self.table_height)

    def silhouette(self, name: str, pose: npt.ArrayLike, box: tuple[int, int, int, int]) -> Array:
        """Fraction of each pixel of the box (x0, y0, x1, y1) that the object covers at ``pose``."""
        x0, y0, x1, y1 = box
        s = SUPERSAMPLE
        uv = self.cam.project(self.points(name, pose)) - (x0 - 0.5, y0 - 0.5)
        hull = cv2.convexHull(np.round(uv * s * 8).astype(np.int32))  # 3 more bits of sub-pixel precision
        fine = np.zeros(((y1 - y0) * s, (x1 - x0) * s), np.float32)
        cv2.fillConvexPoly(fine, hull, 1.0, lineType=cv2.LINE_8, shift=3)
        return cv2.resize(fine, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA).astype(np.float64)

    def expected_area(self, name: str, xy: npt.ArrayLike) -> float:
        """Pixels one unoccluded ``name`` covers standing at ``xy`` (mean over yaws)."""
        yaws = [0.0] if object_info(name).symmetric else [0.0, math.pi / 4, math.pi / 2, 3 * math.pi / 4]
        out = []
        for yaw in yaws:
            uv = self.cam.project(self.points(name, (*np.asarray(xy)[:2], yaw))).astype(np.float32)
            out.append(float(cv2.contourArea(cv2.convexHull(uv))))
        return float(np.mean(out))

    def find_blobs(self, mask: npt.NDArray[np.integer]) -> list[Blob]:
        """Every object blob of a semantic mask (H, W), with its object count from its area."""
        mask = np.asarray(mask)
        if mask.ndim != 2 or mask.shape[::-1] != tuple(self.cam.size):
            raise ValueError(f"mask of shape {mask.shape}; need (H, W) = {self.cam.size[::-1]}, the camera's size")
        out: list[Blob] = []
        for c in components(mask, self.min_area):
            name = OBJECT_NAMES[c.cls - SEG_FIRST_OBJECT]
            typical = self.areas.get(c.cls)
            if typical is None:
                xy = self.cam.ray_to_plane(c.centroid, self.table_height + object_info(name).height / 2)
                typical = self.expected_area(name, xy)
            k = objects_in(c.area, typical)
            out.append(Blob(name, c.pixels, k, k, float(typical)))
        return out

    def iou(self, name: str, pose: npt.ArrayLike, component: npt.NDArray[np.bool_]) -> float:
        """Soft IoU of the silhouette of ``name`` at ``pose`` with a blob (a boolean image)."""
        box = _box(component)
        return _soft_iou(self.silhouette(name, pose, box), component[box[1] : box[3], box[0] : box[2]])

    def fit(
        self, name: str, component: npt.NDArray[np.bool_], hidden: npt.NDArray[np.bool_] | None = None
    ) -> ObjectEstimate:
        """Fit one object's pose to its blob (a boolean image); ``hidden`` pixels (something in front
        of whatever is there) count neither for nor against a silhouette."""
        ys, xs = np.nonzero(component)
        box = _box(component)
        target = component[box[1] : box[3], box[0] : box[2]]
        seen = None if hidden is None else ~hidden[box[1] : box[3], box[0] : box[2]]
        info = object_info(name)
        init_xy = self.cam.ray_to_plane(np.array([xs.mean(), ys.mean()]), self.table_height + info.height / 2)[:2]

        def loss(p: Array) -> float:
            return 1.0 - _soft_iou(self.silhouette(name, p, box), target, seen)

        # A full turn: a model need not look the same turned half round (a bottle's spout).
        yaws = [0.0] if info.symmetric else list(np.linspace(0, 2 * math.pi, 24, endpoint=False))
        starts = sorted((loss(np.array([*init_xy, y])), y) for y in yaws)[:3]
        best: tuple[float, Array] | None = None
        for _, yaw in starts:
            x0 = np.array([*init_xy, yaw])
            res = minimize(
                loss,
                x0,
                method="Nelder-Mead",
                options={"initial_simplex": _simplex(x0), "xatol": 1e-4, "fatol": 1e-4, "maxiter": 200},
            )
            if best is None or res.fun < best[0]:
                best = (float(res.fun), res.x)
        assert best is not None
        pose = best[1].copy()
        pose[2] = math.remainder(pose[2], 2 * math.pi) if not info.symmetric else 0.0
        share = 0.0
        if seen is not None:
            sil = self.silhouette(name, pose, box)
            share = float(sil[~seen].sum()) / max(float(sil.sum()), 1e-9)
        return ObjectEstimate(name, pose, 1.0 - best[0], int(component.sum()), share)

    def fit_blobs(self, blobs: list[Blob], hidden: npt.NDArray[np.bool_] | None = None) -> list[ObjectEstimate]:
        """One pose per object of each blob (a blob of ``k`` objects is split into ``k`` clusters)."""
        return [self.fit(b.name, part, hidden) for b in blobs for part in split_blob(b.pixels, b.objects)]

    def estimate(
        self,
        mask: npt.NDArray[np.integer],
        counts: Mapping[str, int] | None = None,
        hidden: npt.NDArray[np.bool_] | None = None,
    ) -> list[ObjectEstimate]:
        """Every object in a semantic mask with its fitted (x, y, yaw); with ``counts`` (objects per
        class known to be there) blobs are re-counted toward them first (:func:`with_counts`);
        ``hidden`` pixels are left out of the fits."""
        blobs = self.find_blobs(mask)
        if counts is not None:
            blobs = with_counts(blobs, counts)
        return self.fit_blobs(blobs, hidden)


def with_counts(blobs: list[Blob], counts: Mapping[str, int]) -> list[Blob]:
    """``blobs`` re-counted toward the known ``counts`` (objects per class).

    Too few: the blob with the most pixels per object takes one more, while its objects would each
    still cover :data:`SPLIT_SHARE` of a typical object (merged neighbours are split; a class may
    stay short when no blob is big enough, which the caller must resolve). Too many: the blob with
    the fewest pixels per object gives one up (a blob at 0 is dropped). Classes not in ``counts``
    keep their area counts."""
    out: list[Blob] = []
    for name in sorted({b.name for b in blobs} | set(counts)):
        mine = [b for b in blobs if b.name == name]
        if name not in counts:
            out += mine
            continue
        k = [b.by_area for b in mine]
        size = [int(b.pixels.sum()) for b in mine]
        while mine and sum(k) < counts[name]:
            j = max(range(len(k)), key=lambda i: size[i] / (k[i] + 1))
            if size[j] / (k[j] + 1) < SPLIT_SHARE * mine[j].typical:
                break
            k[j] += 1
        while sum(k) > counts[name]:
            j = min((i for i in range(len(k)) if k[i] > 0), key=lambda i: size[i] / k[i])
            k[j] -= 1
        out += [Blob(b.name, b.pixels, b.by_area, n, b.typical) for b, n in zip(mine, k, strict=True) if n > 0]
    return out


def _box(component: npt.NDArray[np.bool_], pad: int = 12) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) around a blob with ``pad`` pixels to spare, inside the image."""
    ys, xs = np.nonzero(component)
    h, w = component.shape
    return (max(0, xs.min() - pad), max(0, ys.min() - pad), min(w, xs.max() + pad + 1), min(h, ys.max() + pad + 1))


def _soft_iou(coverage: Array, target: npt.NDArray[np.bool_], seen: npt.NDArray[np.bool_] | None = None) -> float:
    t = target.astype(np.float64)
    inter, union = np.minimum(coverage, t), np.maximum(coverage, t)
    if seen is not None:
        inter, union = inter[seen], union[seen]
    return float(inter.sum()) / max(float(union.sum()), 1e-9)


def _simplex(x: Array) -> Array:
    steps = np.diag([0.01, 0.01, 0.15])
    return np.vstack([x, x + steps])
