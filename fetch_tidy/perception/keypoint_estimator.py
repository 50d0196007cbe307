"""DOPE-style pose estimation: belief maps of each object's projected 3-D bounding-box corners and
centroid, affinity fields from corners to their centroid, then EPnP for the 6-DoF pose.

As in DOPE (Tremblay et al., 2018), a network predicts nine belief maps (the eight corners of an
object's bounding cuboid and its centroid, projected into the image) and, for each corner, a 2-D
field pointing from the corner toward its object's centroid. Peaks of the centroid map are
objects; each corner peak joins the centroid its field points at; ``cv2.solvePnP`` (EPnP) turns
the 2-D/3-D correspondences into a pose. Here the maps are class-agnostic and an object's class is
read from the semantic segmentation at its centroid (the segmenter is already there), so one small
network serves every class.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
import torch
from torch.nn import functional as F

from fetch_tidy.geometry import quat_mat
from fetch_tidy.perception.camera import Camera
from fetch_tidy.perception.estimators import EstimatorEntry, GoalView
from fetch_tidy.perception.geometric import ObjectEstimate
from fetch_tidy.perception.matching import GoalTargets, targets_from_estimates
from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT, object_info

Array = npt.NDArray[np.float64]

#: Belief maps: eight cuboid corners, then the centroid.
N_POINTS = 9
#: Output channels of the network: the belief maps, then an (x, y) field per corner.
N_CHANNELS = N_POINTS + 2 * (N_POINTS - 1)
#: Spread of a belief peak and reach of the affinity field around a corner, pixels.
SIGMA = 1.5
FIELD_RADIUS = 3.0


def cuboid(name: str) -> Array:
    """The nine key points (9, 3) of ``name`` in its body frame: bounding-box corners, then centroid."""
    info = object_info(name)
    hx, hy = info.half_extents
    h = info.height
    corners = [(sx * hx, sy * hy, z) for z in (0.0, h) for sx in (1, -1) for sy in (1, -1)]
    return np.array([*corners, (0.0, 0.0, h / 2)])


def project_keypoints(name: str, pose: npt.ArrayLike, K: Array, T: Array) -> Array:
    """Pixel coordinates (9, 2) of the key points of ``name`` at ``pose`` (x, y, z, qw, qx, qy, qz),
    seen by a camera with intrinsics ``K`` and world-to-camera ``T`` (OpenCV axes)."""
    p = np.asarray(pose, dtype=np.float64)
    world = cuboid(name) @ quat_mat(p[3:]).T + p[:3]
    cam = world @ T[:3, :3].T + T[:3, 3]
    uv = cam @ K.T
    return uv[:, :2] / uv[:, 2:3]


def render_targets(keypoints: Sequence[Array], size: tuple[int, int]) -> npt.NDArray[np.float32]:
    """Training targets (N_CHANNELS, H, W) of one image from its objects' key points (each (9, 2)):
    Gaussian belief peaks (the maximum where objects meet) and unit corner-to-centroid fields."""
    w, h = size
    out = np.zeros((N_CHANNELS, h, w), np.float32)
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    for kp in keypoints:
        for j in range(N_POINTS):
            d2 = (xs - kp[j, 0]) ** 2 + (ys - kp[j, 1]) ** 2
            np.maximum(out[j], np.exp(-d2 / (2 * SIGMA**2)), out=out[j])
            if j < N_POINTS - 1:
                near = d2 <= FIELD_RADIUS**2
                vec = kp[-1] - kp[j]
                norm = float(np.linalg.norm(vec))
                if norm > 1e-6:
                    out[N_POINTS + 2 * j][near] = vec[0] / norm
                    out[N_POINTS + 2 * j + 1][near] = vec[1] / norm
    return out


def _peaks(belief: npt.NDArray[np.float32], threshold: float) -> list[Array]:
    """Sub-pixel local maxima (x, y) of a belief map above ``threshold`` (3x3 weighted centroid)."""
    t = torch.from_numpy(belief)[None, None]
    peak = (t == F.max_pool2d(t, 3, stride=1, padding=1)) & (t > threshold)
    out = []
    h, w = belief.shape
    for y, x in zip(*np.nonzero(peak[0, 0].numpy()), strict=True):
        y0, y1, x0, x1 = max(0, y - 1), min(h, y + 2), max(0, x - 1), min(w, x + 2)
        patch = np.clip(belief[y0:y1, x0:x1], 0, None)
        gy, gx = np.mgrid[y0:y1, x0:x1]
        s = float(patch.sum()) or 1.0
        out.append(np.array([(patch * gx).sum() / s, (patch * gy).sum() / s]))
    return out


@dataclass
class KeypointEstimator:
    """Object poses from an RGB image with the DOPE-style network.

    Args:
        net: RGB (B, 3, H, W) in [0, 1] -> (B, N_CHANNELS, H, W) maps.
        segment: RGB image (H, W, 3) uint8 -> semantic mask (the object classes).
        cam: the camera at the network's image size.
        table_height: height of the table top.
        threshold: smallest belief of a peak.
        planar: refine EPnP's pose on the table plane: (x, y, yaw) of an upright object standing on
            the table, least squares on the reprojection error from the EPnP pose (or, when that
            is off the table, from the centroid's ray). False: EPnP's 6-DoF pose as it is.
    """

    net: Callable[[torch.Tensor], torch.Tensor]
    segment: Callable[[npt.NDArray[np.uint8]], npt.NDArray[np.uint8]]
    cam: Camera
    table_height: float
    threshold: float = 0.3
    planar: bool = True

    @torch.no_grad()
    def maps(self, rgb: npt.NDArray[np.uint8]) -> npt.NDArray[np.float32]:
        """The network's maps (N_CHANNELS, H, W) of one image."""
        x = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1)[None].float() / 255
        return self.net(x)[0].numpy()

    def estimate(self, rgb: npt.NDArray[np.uint8], mask: npt.NDArray[np.uint8] | None = None) -> list[ObjectEstimate]:
        """Every object found in ``rgb`` (classes from ``mask``, else from the segmenter)."""
        maps = self.maps(rgb)
        mask = self.segment(rgb) if mask is None else mask
        centroids = _peaks(maps[N_POINTS - 1], self.threshold)
        found: list[ObjectEstimate] = []
        corners = [_peaks(maps[j], self.threshold / 2) for j in range(N_POINTS - 1)]
        h, w = mask.shape
        for c in centroids:
            x, y = int(round(c[0])), int(round(c[1]))
            patch = mask[max(0, y - 1) : y + 2, max(0, x - 1) : x + 2].ravel()
            labels = patch[(patch >= SEG_FIRST_OBJECT) & (patch < SEG_FIRST_OBJECT + len(OBJECT_NAMES))]
            if not len(labels):
                continue
            name = OBJECT_NAMES[int(np.bincount(labels).argmax()) - SEG_FIRST_OBJECT]
            img_pts, obj_pts = [c], [cuboid(name)[-1]]
            for j, cands in enumerate(corners):
                best = _join(cands, maps, j, c, centroids)
                if best is not None:
                    img_pts.append(best)
                    obj_pts.append(cuboid(name)[j])
            pose = self._pnp(name, np.array(obj_pts), np.array(img_pts))
            if pose is not None:
                found.append(ObjectEstimate(name, pose, float(maps[N_POINTS - 1, min(y, h - 1), min(x, w - 1)]), 0))
        return found

    def _pnp(self, name: str, obj: Array, img: Array) -> Array | None:
        """(x, y, yaw) of the object from its 2-D/3-D correspondences (EPnP), or None (too few)."""
        if len(obj) < 6:
            return None
        ok, rvec, tvec = cv2.solvePnP(obj, img, self.cam.K, None, flags=cv2.SOLVEPNP_EPNP)
        if not ok:
            return None
        r_obj, _ = cv2.Rodrigues(rvec)
        R, t = self.cam.T[:3, :3], self.cam.T[:3, 3]
        r_world = R.T @ r_obj
        origin = R.T @ (tvec.ravel() - t)
        yaw = 0.0 if object_info(name).symmetric else math.atan2(r_world[1, 0], r_world[0, 0])
        pose = np.array([origin[0], origin[1], yaw])
        if self.planar:
            if abs(origin[2] - self.table_height) > 0.05:  # EPnP lost the depth: start from the centroid's ray
                pose[:2] = self.cam.ray_to_plane(img[0], self.table_height + object_info(name).height / 2)[:2]
            pose = self._on_table(obj, img, pose)
        return pose

    def _on_table(self, obj: Array, img: Array, start: Array) -> Array:
        """(x, y, yaw) minimising the reprojection error of an upright object standing on the table."""
        from scipy.optimize import least_squares

        def residual(p: Array) -> Array:
            c, s = math.cos(p[2]), math.sin(p[2])
            world = obj @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T + (p[0], p[1], self.table_height)
            return (self.cam.project(world) - img).ravel()

        return np.asarray(least_squares(residual, start, loss="soft_l1", f_scale=1.0).x)


def _angle(p: Array, field: npt.NDArray[np.float32], c: Array) -> float:
    """Angle (radians) between the field at peak ``p`` and the direction from ``p`` to ``c``."""
    v = c - p
    return abs(math.remainder(math.atan2(v[1], v[0]) - math.atan2(float(field[1]), float(field[0])), 2 * math.pi))


def _join(
    cands: list[Array], maps: npt.NDArray[np.float32], j: int, centre: Array, centres: list[Array]
) -> Array | None:
    """The peak of corner ``j`` whose field points at ``centre`` (and at no better other centroid)."""
    best, best_err = None, math.radians(30)
    h, w = maps.shape[1:]
    for p in cands:
        x, y = min(int(round(p[0])), w - 1), min(int(round(p[1])), h - 1)
        field = maps[N_POINTS + 2 * j : N_POINTS + 2 * j + 2, y, x]
        if np.linalg.norm(field) < 0.3:
            continue
        err = _angle(p, field, centre)
        if err < best_err and all(_angle(p, field, o) >= err or np.allclose(o, centre) for o in centres):
            best, best_err = p, err
    return best


class KeypointTargets:
    """The DOPE-style network on the imagined RGB (cuboid corners, EPnP on the table plane)."""

    def __init__(self, weights: str | Path | None) -> None:
        self._weights = weights
        self._net: Any = None  # loaded on first use, kept for later episodes

    def read(self, view: GoalView) -> GoalTargets:
        import cv2
        import torch

        from fetch_tidy.imagine.weights import SHIPPED, load_weights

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


#: Its registration (:data:`~fetch_tidy.perception.estimators.ESTIMATORS`).
DOPE = EstimatorEntry(KeypointTargets)
