"""A calibrated pinhole camera: projection of world points and back-projection onto a plane."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from fetch_tidy.errors import ConfigError
from fetch_tidy.rendering import camera_extrinsics, camera_intrinsics

Array = npt.NDArray[np.float64]


class View(Protocol):
    """What the geometric estimator needs of a view of the table: projection, back-projection onto a
    horizontal plane, and the image size (a :class:`Camera`, or a top-down grid of the table)."""

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of the image, pixels."""
        ...

    def project(self, points: npt.ArrayLike) -> Array:
        """(N, 3) world points -> (N, 2) pixel coordinates."""
        ...

    def ray_to_plane(self, uv: npt.ArrayLike, z: float) -> Array:
        """World point (3,) seen at pixel ``uv`` on the horizontal plane at height ``z``."""
        ...


@dataclass(frozen=True)
class Camera:
    """A pinhole camera: intrinsics ``K`` (3, 3) and world-to-camera ``T`` (4, 4, OpenCV axes), image (w, h)."""

    K: Array
    T: Array
    size: tuple[int, int]

    @classmethod
    def of(cls, model: Any, data: Any, camera_id: int, width: int, height: int) -> Camera:
        """The calibration of a MuJoCo camera rendered at ``width`` x ``height``."""
        return cls(
            camera_intrinsics(model, camera_id, width, height), camera_extrinsics(data, camera_id), (width, height)
        )

    def at_size(self, width: int, height: int) -> Camera:
        """The same camera rendered at ``width`` x ``height`` (the same field of view)."""
        w, h = self.size
        K = self.K.copy()
        K[0, 0] *= height / h
        K[1, 1] *= height / h
        K[0, 2] = (K[0, 2] + 0.5) * width / w - 0.5
        K[1, 2] = (K[1, 2] + 0.5) * height / h - 0.5
        return Camera(K, self.T, (width, height))

    @cached_property
    def pixel_rays(self) -> Array:
        """(H * W, 3) camera-frame direction of every pixel (row-major), scaled to unit depth."""
        w, h = self.size
        v, u = np.mgrid[0:h, 0:w]
        K = self.K
        return np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones((h, w))], -1).reshape(-1, 3)

    def project(self, points: npt.ArrayLike) -> Array:
        """(N, 3) world points -> (N, 2) pixel coordinates."""
        cam = np.asarray(points, dtype=np.float64) @ self.T[:3, :3].T + self.T[:3, 3]
        uv = cam @ self.K.T
        return uv[:, :2] / uv[:, 2:3]

    def ray_to_plane(self, uv: npt.ArrayLike, z: float) -> Array:
        """World point (3,) where the ray through pixel ``uv`` meets the horizontal plane at height ``z``."""
        u = np.asarray(uv, dtype=np.float64)
        d_cam = np.linalg.solve(self.K, np.array([u[0], u[1], 1.0]))
        r = self.T[:3, :3].T
        origin = -r @ self.T[:3, 3]
        d = r @ d_cam
        if abs(d[2]) < 1e-9:
            raise ConfigError("the camera ray is parallel to the plane; the camera must look down at the table")
        return origin + (z - origin[2]) / d[2] * d
