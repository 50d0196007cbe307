"""Geometric pose estimation: a semantic mask + the camera model + the known table plane -> the
position and yaw of each object on the table.

Every object stands upright on the table, so its pose is (x, y, yaw). For each connected
component of an object class (split into as many objects as its area says, see
:func:`fetch_tidy.imagine.metrics.count_objects`), the estimator fits the object's silhouette:
the projection of its bounding prism (a box, or a 16-sided prism for cylinders) rendered at a
candidate pose is compared with the mask by IoU, over a yaw grid and then a local search in
(x, y, yaw). It needs no depth, so it works on imagined goal images as well as on camera images.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt
from scipy.optimize import minimize

from fetch_tidy.perception.camera import Camera
from fetch_tidy.scene.builder import SEG_FIRST_OBJECT
from fetch_tidy.scene.catalog import OBJECT_NAMES, object_info

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class ObjectEstimate:
    """One object found in a mask: class name, (x, y, yaw) on the table, and the silhouette IoU."""

    name: str
    pose: Array
    iou: float
    pixels: int


def prism(name: str, yaw: float = 0.0, xy: tuple[float, float] = (0.0, 0.0), z0: float = 0.0) -> Array:
    """Corners of the object's bounding prism at (x, y, yaw) standing on height ``z0``: (N, 3)."""
    info = object_info(name)
    hx, hy = info.half_extents
    if info.shape == "cylinder":
        a = np.linspace(0, 2 * math.pi, 16, endpoint=False)
        base = np.stack([hx * np.cos(a), hx * np.sin(a)], 1)
    else:
        base = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    c, s = math.cos(yaw), math.sin(yaw)
    rot = base @ np.array([[c, s], [-s, c]]) + np.asarray(xy)
    lo = np.column_stack([rot, np.full(len(rot), z0)])
    hi = np.column_stack([rot, np.full(len(rot), z0 + info.height)])
    return np.vstack([lo, hi])


#: Supersampling of silhouettes: coverage is computed on a grid this much finer than the image,
#: so the fit's objective changes smoothly with the pose instead of in whole-pixel steps.
SUPERSAMPLE = 4


def silhouette(cam: Camera, name: str, pose: Array, z0: float, box: tuple[int, int, int, int]) -> Array:
    """Fraction of each pixel of the box (x0, y0, x1, y1) that the object covers at ``pose``."""
    x0, y0, x1, y1 = box
    s = SUPERSAMPLE
    uv = cam.project(prism(name, float(pose[2]), (float(pose[0]), float(pose[1])), z0)) - (x0 - 0.5, y0 - 0.5)
    hull = cv2.convexHull(np.round(uv * s * 8).astype(np.int32))  # 3 more bits of sub-pixel precision
    fine = np.zeros(((y1 - y0) * s, (x1 - x0) * s), np.float32)
    cv2.fillConvexPoly(fine, hull, 1.0, lineType=cv2.LINE_8, shift=3)
    return cv2.resize(fine, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA).astype(np.float64)


def fit_object(
    cam: Camera, name: str, component: npt.NDArray[np.bool_], z0: float, init_xy: Array | None = None
) -> ObjectEstimate:
    """Fit one object's pose to its mask component (a boolean image)."""
    ys, xs = np.nonzero(component)
    pad = 12
    h, w = component.shape
    box = (max(0, xs.min() - pad), max(0, ys.min() - pad), min(w, xs.max() + pad + 1), min(h, ys.max() + pad + 1))
    target = component[box[1] : box[3], box[0] : box[2]].astype(np.float64)
    info = object_info(name)
    if init_xy is None:
        init_xy = cam.ray_to_plane(np.array([xs.mean(), ys.mean()]), z0 + info.height / 2)[:2]

    def loss(p: Array) -> float:
        sil = silhouette(cam, name, p, z0, box)  # soft IoU of the coverage and the mask
        inter = float(np.minimum(sil, target).sum())
        union = float(np.maximum(sil, target).sum())
        return 1.0 - inter / max(union, 1e-9)

    yaws = [0.0] if info.symmetric else list(np.linspace(0, math.pi, 12, endpoint=False))
    starts = sorted((loss(np.array([*init_xy, y])), y) for y in yaws)[:3]
    best: tuple[float, Array] | None = None
    for _, yaw in starts:
        res = minimize(
            loss,
            np.array([*init_xy, yaw]),
            method="Nelder-Mead",
            options={
                "initial_simplex": _simplex(np.array([*init_xy, yaw])),
                "xatol": 1e-4,
                "fatol": 1e-4,
                "maxiter": 200,
            },
        )
        if best is None or res.fun < best[0]:
            best = (float(res.fun), res.x)
    assert best is not None
    pose = best[1].copy()
    pose[2] = math.remainder(pose[2], math.pi) if not info.symmetric else 0.0
    return ObjectEstimate(name, pose, 1.0 - best[0], int(component.sum()))


def _simplex(x: Array) -> Array:
    steps = np.diag([0.01, 0.01, 0.15])
    return np.vstack([x, x + steps])


def expected_area(cam: Camera, name: str, xy: Array, z0: float) -> float:
    """Pixels one unoccluded object of class ``name`` covers standing at ``xy`` (mean over yaws)."""
    yaws = [0.0] if object_info(name).symmetric else [0.0, math.pi / 4, math.pi / 2, 3 * math.pi / 4]
    areas = []
    for yaw in yaws:
        uv = cam.project(prism(name, yaw, (float(xy[0]), float(xy[1])), z0)).astype(np.float32)
        areas.append(float(cv2.contourArea(cv2.convexHull(uv))))
    return float(np.mean(areas))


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


def find_blobs(
    mask: npt.NDArray[np.integer],
    cam: Camera,
    table_height: float,
    areas: dict[int, float] | None = None,
    min_area: int = 6,
) -> list[Blob]:
    """Every object component of a semantic mask, with its object count from its area.

    The typical area of a class is ``areas[class id]`` when given (e.g. the segmenter's table of
    visible areas), else the area of its silhouette at the component's place (:func:`expected_area`).
    """
    mask = np.asarray(mask)
    if mask.ndim != 2 or mask.shape[::-1] != tuple(cam.size):
        raise ValueError(f"mask of shape {mask.shape}; need (H, W) = {cam.size[::-1]}, the camera's image size")
    out: list[Blob] = []
    for cls in np.unique(mask):
        if cls < SEG_FIRST_OBJECT or cls >= SEG_FIRST_OBJECT + len(OBJECT_NAMES):
            continue
        name = OBJECT_NAMES[int(cls) - SEG_FIRST_OBJECT]
        n, labels, stats, cents = cv2.connectedComponentsWithStats((mask == cls).astype(np.uint8), connectivity=8)
        for i in range(1, n):
            area = int(stats[i, cv2.CC_STAT_AREA])
            if area < min_area:
                continue
            typical = (areas or {}).get(int(cls))
            if typical is None:
                xy = cam.ray_to_plane(cents[i], table_height + object_info(name).height / 2)[:2]
                typical = expected_area(cam, name, xy, table_height)
            k = max(1, round(area / typical))
            out.append(Blob(name, labels == i, k, k, float(typical)))
    return out


#: A blob takes one more object only while each of its objects would still cover this share of
#: a typical object's area: a blob too small for that is one object, and the class is short.
SPLIT_SHARE = 0.6


def with_counts(blobs: list[Blob], counts: dict[str, int]) -> list[Blob]:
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


def fit_blobs(blobs: list[Blob], cam: Camera, table_height: float) -> list[ObjectEstimate]:
    """Fit one pose per object of each blob (a blob of ``k`` objects is split into ``k`` clusters)."""
    return [fit_object(cam, b.name, part, table_height) for b in blobs for part in _split(b.pixels, b.objects)]


def estimate_poses(
    mask: npt.NDArray[np.integer],
    cam: Camera,
    table_height: float,
    areas: dict[int, float] | None = None,
    counts: dict[str, int] | None = None,
) -> list[ObjectEstimate]:
    """Every object in a semantic mask, with its fitted (x, y, yaw) on the table.

    Args:
        mask: semantic mask (H, W) of class ids, at the camera's image size.
        cam: the camera that saw (or imagined) it.
        table_height: height of the table top, metres.
        areas: typical visible area per class id (see :func:`find_blobs`).
        counts: objects per class known to be there (e.g. seen in the messy scene): blobs are
            split or merged to hold exactly that many (:func:`with_counts`).
    """
    blobs = find_blobs(mask, cam, table_height, areas)
    if counts is not None:
        blobs = with_counts(blobs, counts)
    return fit_blobs(blobs, cam, table_height)


def _split(comp: npt.NDArray[np.bool_], k: int) -> list[npt.NDArray[np.bool_]]:
    ys, xs = np.nonzero(comp)
    if k == 1 or len(xs) < 2 * k:
        return [comp]
    pts = np.column_stack([xs, ys]).astype(np.float32)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 0.1)
    cv2.setRNGSeed(0)  # the same mask always splits the same way
    _, lab, _ = cv2.kmeans(pts, k, None, crit, 5, cv2.KMEANS_PP_CENTERS)
    parts = []
    for j in range(k):
        m = np.zeros_like(comp)
        sel = lab.ravel() == j
        m[ys[sel], xs[sel]] = True
        parts.append(m)
    return parts
