"""Mesh files: read them as MuJoCo does, their bounds, and decimated copies for fast rendering.

Decimated copies keep rendering from being bound by the 16k-face YCB meshes.
The source mesh is read through MuJoCo itself (so ``.msh`` and ``.obj`` are
interpreted exactly as MuJoCo reads them) and simplified with quadric edge
collapse (fast-simplification); each kept vertex then snaps to the original
vertex it replaced that lies nearest its new position, with that vertex's
texture coordinate, so textures stay in place. The result is written once as
a MuJoCo ``.msh`` file in the asset cache.
"""

from __future__ import annotations

from pathlib import Path

import fast_simplification
import mujoco
import numpy as np
import numpy.typing as npt

from fetch_tidy.atomic import write_bytes
from fetch_tidy.errors import ObjectSetError
from fetch_tidy.scene.asset_cache import cache_key, cached, check_msh, read_cached_json, write_cached_json

MeshArrays = tuple[npt.NDArray[np.float64], npt.NDArray[np.float64] | None, npt.NDArray[np.int64]]


def load_mesh_arrays(path: Path) -> MeshArrays:
    """Vertices (n, 3) in the file's frame, per-vertex texture coordinates (n, 2) or None, faces (m, 3)."""
    spec = mujoco.MjSpec()
    mesh = spec.add_mesh()
    mesh.name = "m"
    mesh.file = str(path)
    try:
        m = spec.compile()
    except ValueError as exc:
        raise ObjectSetError(f"MuJoCo cannot read the mesh {path}: {exc}") from None
    va, nv = m.mesh_vertadr[0], m.mesh_vertnum[0]
    fa, nf = m.mesh_faceadr[0], m.mesh_facenum[0]
    verts = np.asarray(m.mesh_vert[va : va + nv], dtype=np.float64)
    faces = np.asarray(m.mesh_face[fa : fa + nf], dtype=np.int64)
    # Compiled meshes sit in their inertial frame; move them back to the file's frame.
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, m.mesh_quat[0])
    verts = verts @ rot.reshape(3, 3).T + m.mesh_pos[0]
    ta, nt = m.mesh_texcoordadr[0], m.mesh_texcoordnum[0]
    if ta < 0 or nt == 0:
        return verts, None, faces
    uv = np.asarray(m.mesh_texcoord[ta : ta + nt], dtype=np.float64)
    ftex = np.asarray(m.mesh_facetexcoord[fa : fa + nf], dtype=np.int64)
    pairs = np.stack([faces.ravel(), ftex.ravel()], axis=1)
    uniq, inverse = np.unique(pairs, axis=0, return_inverse=True)
    return verts[uniq[:, 0]], uv[uniq[:, 1]], inverse.reshape(-1, 3)


def decimate(
    verts: npt.NDArray[np.float64], uv: npt.NDArray[np.float64] | None, faces: npt.NDArray[np.int64], max_faces: int
) -> MeshArrays:
    """Simplify to about ``max_faces`` triangles; a mesh already that small is returned unchanged."""
    if len(faces) <= max_faces:
        return verts, uv, faces
    reduction = 1.0 - max_faces / len(faces)
    _, _, collapses = fast_simplification.simplify(verts, faces, reduction, return_collapses=True)
    new_verts, new_faces, mapping = fast_simplification.replay_simplification(verts, faces, collapses)
    # Each kept vertex snaps to the original vertex of its cluster nearest the optimal position,
    # and takes that vertex's texture coordinate: the texture stays where it was painted.
    idx = np.flatnonzero(mapping >= 0)
    target = mapping[idx]
    dist = np.linalg.norm(verts[idx] - np.asarray(new_verts)[target], axis=1)
    order = np.lexsort((dist, target))
    first = np.ones(len(order), bool)
    first[1:] = target[order][1:] != target[order][:-1]
    chosen = idx[order][first]
    out_verts = np.asarray(new_verts, np.float64).copy()
    out_verts[target[order][first]] = verts[chosen]
    out_uv = None
    if uv is not None:
        out_uv = np.zeros((len(new_verts), 2))
        out_uv[target[order][first]] = uv[chosen]
    return out_verts, out_uv, np.asarray(new_faces, np.int64)


def write_msh(path: Path, verts: npt.ArrayLike, uv: npt.ArrayLike | None, faces: npt.ArrayLike) -> None:
    """Write a MuJoCo binary ``.msh`` file (no normals: MuJoCo computes them), atomically."""
    v = np.asarray(verts, np.float32)
    f = np.asarray(faces, np.int32)
    t = np.asarray(uv, np.float32) if uv is not None else np.zeros((0, 2), np.float32)
    header = np.array([len(v), 0, len(t), len(f)], np.int32)
    write_bytes(path, header.tobytes() + v.tobytes() + t.tobytes() + f.tobytes())


def decimated_mesh(src: Path, max_faces: int, cache_dir: Path) -> Path:
    """Path of a cached ``.msh`` copy of ``src`` with at most about ``max_faces`` faces (made on first use)."""
    out = cache_dir / "meshes" / f"{src.stem}-{max_faces}-{cache_key(src, max_faces)}.msh"

    def make() -> Path:
        write_msh(out, *decimate(*load_mesh_arrays(src), max_faces))
        return out

    return cached(out, check_msh, make)


def mesh_bounds(path: Path, cache_dir: Path) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Axis-aligned (min, max) corners (3,) of a mesh in its file's frame, metres; cached per file."""
    out = cache_dir / "bounds" / f"{path.stem}-{cache_key(path)}.json"

    def read(entry: Path) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        d = read_cached_json(entry)
        lo, hi = np.asarray(d["min"], dtype=np.float64), np.asarray(d["max"], dtype=np.float64)
        if lo.shape != (3,) or hi.shape != (3,):
            raise ValueError("bounds are not two 3-vectors")
        return lo, hi

    def make() -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        verts = load_mesh_arrays(path)[0]
        lo, hi = verts.min(0), verts.max(0)
        write_cached_json(out, {"min": lo.tolist(), "max": hi.tolist()})
        return lo, hi

    return cached(out, read, make)


def footprint_turn(path: Path, cache_dir: Path, long_along_x: bool) -> tuple[float, npt.NDArray[np.float64]]:
    """Yaw (radians) that squares a mesh's footprint to its frame, and the footprint's centre (2,)
    in the file's frame: turned by the yaw about z, the mesh's smallest enclosing rectangle in the
    xy plane has its long side along x (``long_along_x``) or y. Cached per file."""
    out = cache_dir / "footprint" / f"{path.stem}-{cache_key(path)}-{int(long_along_x)}.json"

    def read(entry: Path) -> tuple[float, npt.NDArray[np.float64]]:
        d = read_cached_json(entry)
        centre = np.asarray(d["centre"], dtype=np.float64)
        if centre.shape != (2,):
            raise ValueError("the centre is not a 2-vector")
        return float(d["turn"]), centre

    def make() -> tuple[float, npt.NDArray[np.float64]]:
        import cv2

        verts = load_mesh_arrays(path)[0]
        (cx, cy), (w, h), angle = cv2.minAreaRect(np.asarray(verts[:, :2], dtype=np.float32))
        long_axis = np.radians(angle if w >= h else angle + 90.0)
        turn = -long_axis if long_along_x else np.pi / 2 - long_axis
        turn = float(
            np.remainder(turn + np.pi / 2, np.pi) - np.pi / 2
        )  # the smallest turn: a half turn is the same rectangle
        write_cached_json(out, {"turn": turn, "centre": [float(cx), float(cy)]})
        return turn, np.array([cx, cy], dtype=np.float64)

    return cached(out, read, make)
