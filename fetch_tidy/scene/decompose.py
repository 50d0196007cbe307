"""Collision boxes for a concave object: a few boxes that together hug its shape.

MuJoCo collides a mesh as its convex hull, which for an L-shaped object (the
power drill lying flat) fills the gap between its handle and its barrel, so no
grasp of the handle can fit between the fingers. This module splits the
object's volume into boxes instead:

1. the mesh surface is sampled (area-weighted) and binned into voxels;
2. each column of voxels is filled between the lowest and highest surface
   point in it (exact for objects lying flat, whose columns are solid);
3. starting from the bounds of all filled voxels, the box that wastes the most
   empty volume is split in two at the plane that leaves the least empty
   volume, until every box is mostly full or ``max_boxes`` is reached.

The boxes bound their voxels, so they enclose the sampled shape.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from fetch_tidy.geometry import quat_mat
from fetch_tidy.scene.asset_cache import cache_key, cached, read_cached_json, write_cached_json
from fetch_tidy.scene.meshes import load_mesh_arrays
from fetch_tidy.scene.object_model import Part

#: Voxel edge, metres.
VOXEL = 0.004
#: A box at least this full of the object's voxels is not split further.
FULL = 0.8
#: Most boxes one object collides as.
MAX_BOXES = 8


def surface_samples(
    verts: npt.NDArray[np.float64], faces: npt.NDArray[np.int64], n: int = 40000, seed: int = 0
) -> npt.NDArray[np.float64]:
    """``n`` points spread uniformly over the mesh surface, plus its vertices, (n + v, 3)."""
    tri = verts[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(faces), size=n, p=area / area.sum())
    u, v = rng.random((2, n))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    t = tri[pick]
    pts = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
    return np.vstack([pts, verts])


def solid_voxels(points: npt.NDArray[np.float64], voxel: float = VOXEL) -> tuple[npt.NDArray[np.bool_], np.ndarray]:
    """Occupancy grid (nx, ny, nz) of the points' columns filled from their lowest to highest
    point, and the grid's lower corner (3,)."""
    lo = points.min(0)
    idx = np.floor((points - lo) / voxel).astype(np.int64)
    shape = idx.max(0) + 1
    low = np.full(shape[:2], shape[2], dtype=np.int64)
    high = np.full(shape[:2], -1, dtype=np.int64)
    np.minimum.at(low, (idx[:, 0], idx[:, 1]), idx[:, 2])
    np.maximum.at(high, (idx[:, 0], idx[:, 1]), idx[:, 2])
    z = np.arange(shape[2])
    grid = (z >= low[..., None]) & (z <= high[..., None])
    return grid, lo


def _tight(grid: npt.NDArray[np.bool_], lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The smallest index box inside [lo, hi) holding every filled voxel there, or None if empty."""
    sub = grid[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
    if not sub.any():
        return None
    out_lo, out_hi = lo.copy(), lo.copy()
    for axis in range(3):
        other = tuple(a for a in range(3) if a != axis)
        filled = np.flatnonzero(sub.any(axis=other))
        out_lo[axis] += filled[0]
        out_hi[axis] += filled[-1] + 1
    return out_lo, out_hi


def _waste(grid: npt.NDArray[np.bool_], box: tuple[np.ndarray, np.ndarray]) -> int:
    lo, hi = box
    return int(np.prod(hi - lo)) - int(grid[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]].sum())


def _best_split(
    grid: npt.NDArray[np.bool_], box: tuple[np.ndarray, np.ndarray]
) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """The two tight boxes of the split of ``box`` that wastes the least, or None if nothing splits it."""
    lo, hi = box
    best, best_waste = None, _waste(grid, box)
    for axis in range(3):
        for cut in range(lo[axis] + 1, hi[axis]):
            a_hi, b_lo = hi.copy(), lo.copy()
            a_hi[axis], b_lo[axis] = cut, cut
            parts = [p for p in (_tight(grid, lo, a_hi), _tight(grid, b_lo, hi)) if p is not None]
            waste = sum(_waste(grid, p) for p in parts)
            if waste < best_waste:
                best, best_waste = parts, waste
    return best


def box_decomposition(
    verts: npt.NDArray[np.float64], faces: npt.NDArray[np.int64], max_boxes: int = MAX_BOXES, voxel: float = VOXEL
) -> list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]]:
    """Boxes (centre (3,), half size (3,)), in the mesh's frame, that together enclose the mesh."""
    if max_boxes < 1:
        raise ValueError(f"max_boxes={max_boxes}; allowed: 1 or more")
    grid, origin = solid_voxels(surface_samples(verts, faces), voxel)
    whole = _tight(grid, np.zeros(3, dtype=np.int64), np.array(grid.shape))
    assert whole is not None  # the samples fill at least one voxel
    boxes = [whole]
    while len(boxes) < max_boxes:
        fill = [1 - _waste(grid, b) / np.prod(b[1] - b[0]) for b in boxes]
        order = [i for i in np.argsort([-_waste(grid, b) for b in boxes]) if fill[i] < FULL]
        split = next(((i, s) for i in order if (s := _best_split(grid, boxes[i])) is not None), None)
        if split is None:
            break
        i, parts = split
        boxes[i : i + 1] = parts
    return [((lo + hi) / 2 * voxel + origin, (hi - lo) / 2 * voxel) for lo, hi in boxes]


def box_parts(mesh: Path, pos: Sequence[float], quat: Sequence[float], cache_dir: Path) -> tuple[Part, ...]:
    """Collision boxes of the concave mesh file ``mesh`` placed in its body at ``pos`` turned by
    ``quat`` (wxyz); computed once per file and placement and cached."""
    out = cache_dir / "boxes" / f"{mesh.stem}-{cache_key(mesh, tuple(pos), tuple(quat), VOXEL, MAX_BOXES)}.json"

    def read(entry: Path) -> tuple[Part, ...]:
        return _parts(read_cached_json(entry))

    def make() -> tuple[Part, ...]:
        verts, _, faces = load_mesh_arrays(mesh)
        placed = verts @ quat_mat(quat).T + np.asarray(pos, dtype=np.float64)
        # Rounded to 10 micrometres: the same mesh read from another copy (float32 vertices) gives the same boxes.
        boxes = [[np.round(c, 5).tolist(), np.round(h, 5).tolist()] for c, h in box_decomposition(placed, faces)]
        write_cached_json(out, boxes)
        return _parts(boxes)

    return cached(out, read, make)


def _parts(boxes: Any) -> tuple[Part, ...]:
    """Box parts from cached (centre, half sizes) pairs; anything else is a ``ValueError``."""
    if not isinstance(boxes, list) or not boxes:
        raise ValueError("no boxes")
    parts = []
    for c, h in boxes:
        c, h = [float(v) for v in c], [float(v) for v in h]
        if len(c) != 3 or len(h) != 3 or min(h) <= 0:
            raise ValueError(f"box ({c}, {h}) is not a centre and three positive half sizes")
        parts.append(Part("box", (h[0], h[1], h[2]), (c[0], c[1], c[2])))
    return tuple(parts)
