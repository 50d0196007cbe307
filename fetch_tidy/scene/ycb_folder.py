"""Read real YCB objects from a folder, in either of the two supported layouts.

* **MuJoCo layout** (as shipped for development in ``shared/ycb``): ``objects.json``
  beside ``meshes/NAME.msh`` and ``textures/NAME.png``; the JSON gives each
  object's collision primitive, mass and visual-mesh offset (``pos`` with
  ``euler`` in radians, or a wxyz ``quat``). The compact copy shipped in the
  package (:mod:`fetch_tidy.scene.compact_set`) is in this layout, its entries
  marked ``"footprint_centred": true``: their offsets are already in the body
  frame described below and are used as they are.
* **Official YCB layout** (``fetch-tidy assets ycb`` downloads it):
  ``NAME/google_16k/textured.obj`` and ``NAME/google_16k/texture_map.png``.
  Collision shapes are fitted to the mesh bounds from the catalogue's shape
  (cylinder, box, or the mesh's convex hull), masses come from the catalogue.

In both, each body is re-centred so that its origin is the centre of the
footprint at the bottom, z up, and textures are downscaled once and cached.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from fetch_tidy.atomic import file_sha256
from fetch_tidy.errors import ObjectSetError
from fetch_tidy.scene.asset_cache import downscaled_texture
from fetch_tidy.scene.catalog import CATALOG, OBJECT_NAMES, ObjectInfo
from fetch_tidy.scene.decompose import box_parts
from fetch_tidy.scene.meshes import decimated_mesh, footprint_turn, mesh_bounds
from fetch_tidy.scene.object_model import MeshAsset, ObjectModel, Part

YCB_ENV = "FETCH_TIDY_YCB_DIR"
LAYOUT_MUJOCO = "mujoco"
LAYOUT_OFFICIAL = "google_16k"
#: Triangles of the mesh a concave object's collision boxes are made from (those of the compact copy).
DECOMPOSED_FACES = 2000


def detect_layout(folder: Path) -> str:
    """Return the layout of ``folder`` or raise saying what a YCB folder must hold."""
    if not folder.is_dir():
        raise ObjectSetError(f"YCB folder {folder} does not exist or is not a folder")
    if (folder / "objects.json").is_file():
        return LAYOUT_MUJOCO
    if any((folder / n / "google_16k" / "textured.obj").is_file() for n in OBJECT_NAMES):
        return LAYOUT_OFFICIAL
    raise ObjectSetError(
        f"{folder} is not a YCB folder: expected objects.json with meshes/ and textures/ "
        f"(MuJoCo layout) or NAME/google_16k/textured.obj (official YCB layout) for NAME in "
        f"{', '.join(OBJECT_NAMES)}"
    )


def available_objects(folder: Path) -> tuple[str, ...]:
    """Names of the catalogue objects present in ``folder``."""
    layout = detect_layout(folder)
    if layout == LAYOUT_MUJOCO:
        objs = _read_index(folder)
        return tuple(n for n in OBJECT_NAMES if n in objs)
    return tuple(n for n in OBJECT_NAMES if (folder / n / "google_16k" / "textured.obj").is_file())


def load_ycb_models(
    folder: Path, names: tuple[str, ...], cache_dir: Path, texture_size: int = 1024, mesh_faces: int = 2000
) -> dict[str, ObjectModel]:
    """Load the models of ``names`` from a YCB folder.

    Args:
        folder: a YCB folder in one of the two layouts.
        names: object names to load (each must be present).
        cache_dir: where downscaled textures and mesh bounds are cached.
        texture_size: longest side of the textures used, pixels.
        mesh_faces: triangles per drawn mesh (decimated copies are cached); 0 keeps the full mesh.

    Raises:
        ObjectSetError: the folder is missing or malformed, or lacks a requested object.
    """
    folder = Path(folder).resolve()
    layout = detect_layout(folder)
    present = available_objects(folder)
    missing = [n for n in names if n not in present]
    if missing:
        raise ObjectSetError(
            f"YCB folder {folder} lacks {', '.join(missing)}; it holds: {', '.join(present) or 'nothing'}"
        )
    if layout == LAYOUT_MUJOCO:
        index = _read_index(folder)
        models = {n: _mujoco_layout_model(folder, n, index[n], cache_dir, texture_size) for n in names}
    else:
        models = {n: _official_layout_model(folder, n, cache_dir, texture_size) for n in names}
    if mesh_faces > 0:
        models = {n: _with_decimated_meshes(m, mesh_faces, cache_dir) for n, m in models.items()}
    return models


def _with_decimated_meshes(model: ObjectModel, mesh_faces: int, cache_dir: Path) -> ObjectModel:
    meshes = {k: replace(a, file=decimated_mesh(a.file, mesh_faces, cache_dir)) for k, a in model.meshes.items()}
    return replace(model, meshes=meshes)


def mismatches(folder: Path, recorded: dict[str, str]) -> list[str]:
    """The files of ``recorded`` (path relative to ``folder`` -> SHA-256) missing or not as recorded."""
    return [
        rel for rel, digest in recorded.items() if not (folder / rel).is_file() or file_sha256(folder / rel) != digest
    ]


def _check_recorded(folder: Path, where: str, recorded: Any) -> None:
    """An entry that records its files' SHA-256 (the shipped compact copy, and every copy
    ``fetch-tidy assets compact`` makes) must match it: a damaged or changed file is named here,
    not a mesh MuJoCo fails on later."""
    if not isinstance(recorded, dict):
        raise ObjectSetError(f"{where}: sha256 must map its files to SHA-256 digests")
    bad = [
        rel for rel, digest in recorded.items() if not (folder / rel).is_file() or file_sha256(folder / rel) != digest
    ]
    if bad:
        raise ObjectSetError(
            f"{folder}: not as its objects.json records them (damaged or changed): {', '.join(bad)}; "
            "reinstall fetch-tidy for the shipped copy, or make the folder again (fetch-tidy assets compact)"
        )


def _read_index(folder: Path) -> dict[str, Any]:
    path = folder / "objects.json"
    try:
        data = json.loads(path.read_text())
        objs = data["objects"]
        if not isinstance(objs, dict):
            raise TypeError("'objects' is not a mapping")
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ObjectSetError(f"{path} is malformed: {exc!r}; expected {{'objects': {{NAME: {{...}}}}}}") from None
    return objs


def _squared(
    mesh: Path, cache_dir: Path, name: str, vpos: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(quat, pos, footprint centre) placing a mesh turned about z so that its footprint is square
    to the body frame, long side as the catalogue has it. A mesh with no axes of its own (the YCB
    mustard bottle's stands turned some 20 degrees) then has the catalogue's sides as its sides,
    and grasps close across them."""
    hx, hy = CATALOG[name].half_extents
    turn, rect_centre = footprint_turn(mesh, cache_dir, hx >= hy)
    quat = np.array([np.cos(turn / 2), 0.0, 0.0, np.sin(turn / 2)])
    pos = _rotate(quat, vpos)
    centre = _rotate(quat, np.array([rect_centre[0], rect_centre[1], (lo[2] + hi[2]) / 2])) + pos
    return quat, pos, centre


def _euler_quat(euler: list[float]) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_euler2Quat(q, np.asarray(euler, dtype=np.float64), "xyz")
    return q


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, v, q)
    return out


def _tuple3(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _mujoco_layout_model(
    folder: Path, name: str, entry: dict[str, Any], cache_dir: Path, texture_size: int
) -> ObjectModel:
    where = f"{folder / 'objects.json'} entry {name!r}"
    try:
        mesh = folder / entry["mesh"]
        texture = folder / entry["texture"]
        vpos = np.asarray(entry["visual_offset"]["pos"], dtype=np.float64)
        offset = entry["visual_offset"]
        vquat = np.asarray(offset["quat"], dtype=np.float64) if "quat" in offset else _euler_quat(offset["euler"])
        mass = float(entry["mass_kg"])
        col = entry["collision"]
        ctype = str(col["type"])
        cpos = np.asarray(col["pos"], dtype=np.float64)
        csize = tuple(float(s) for s in col.get("size", ()))
    except (KeyError, TypeError, ValueError) as exc:
        raise ObjectSetError(f"{where} is malformed: missing or bad field {exc!s}") from None
    for f in (mesh, texture):
        if not f.is_file():
            raise ObjectSetError(f"{where} names {f}, which does not exist")
    _check_recorded(folder, where, entry.get("sha256") or {})
    if ctype not in ("box", "cylinder", "mesh"):
        raise ObjectSetError(f"{where}: collision type {ctype!r}; allowed: box, cylinder, mesh")
    info = CATALOG[name]
    if entry.get("footprint_centred"):  # offsets already in the footprint-centred frame (the compact copy)
        shift = np.zeros(3)
    else:
        lo, hi = mesh_bounds(mesh, cache_dir)
        centre = _rotate(vquat, (lo + hi) / 2) + vpos
        if ctype == "mesh" and not any(vquat[1:]):
            vquat, vpos, centre = _squared(mesh, cache_dir, name, vpos, lo, hi)
        shift = np.array([-centre[0], -centre[1], 0.0])
    visual = Part("mesh", pos=_tuple3(vpos + shift), quat=tuple(vquat), mesh=name)
    if ctype == "mesh":
        collision = _mesh_collision(info, mesh, visual, cache_dir)
    else:
        collision = (Part(ctype, csize, _tuple3(cpos + shift)),)
    tex = downscaled_texture(texture, texture_size, cache_dir)
    return ObjectModel(
        info=info,
        source="ycb",
        mass=mass,
        visual=(visual,),
        collision=collision,
        meshes={name: MeshAsset(mesh, tex)},
    )


def _mesh_collision(info: ObjectInfo, mesh: Path, visual: Part, cache_dir: Path) -> tuple[Part, ...]:
    """What a mesh-shaped object collides as: its convex hull, or boxes for a concave object."""
    if info.concave:
        # From the mesh decimated as the shipped compact copy's: the full-size set and the
        # compact copy then give the same boxes.
        return box_parts(decimated_mesh(mesh, DECOMPOSED_FACES, cache_dir), visual.pos, visual.quat, cache_dir)
    return (Part("mesh", pos=visual.pos, quat=visual.quat, mesh=visual.mesh),)


def _official_layout_model(folder: Path, name: str, cache_dir: Path, texture_size: int) -> ObjectModel:
    base = folder / name / "google_16k"
    mesh, texture = base / "textured.obj", base / "texture_map.png"
    if not texture.is_file():
        raise ObjectSetError(f"{base} lacks texture_map.png")
    lo, hi = mesh_bounds(mesh, cache_dir)
    c = (lo + hi) / 2
    half = (hi - lo) / 2
    pos = (-float(c[0]), -float(c[1]), -float(lo[2]))
    visual = Part("mesh", pos=pos, mesh=name)
    info = CATALOG[name]
    if info.shape not in ("cylinder", "box"):
        quat, vpos, centre = _squared(mesh, cache_dir, name, np.array([0.0, 0.0, -float(lo[2])]), lo, hi)
        visual = Part("mesh", pos=_tuple3(vpos - [centre[0], centre[1], 0.0]), quat=tuple(quat), mesh=name)
    if info.shape == "cylinder":
        collision: tuple[Part, ...] = (
            Part("cylinder", (float(max(half[0], half[1])), float(half[2])), (0.0, 0.0, float(half[2]))),
        )
    elif info.shape == "box":
        collision = (Part("box", (float(half[0]), float(half[1]), float(half[2])), (0.0, 0.0, float(half[2]))),)
    else:
        collision = _mesh_collision(info, mesh, visual, cache_dir)
    tex = downscaled_texture(texture, texture_size, cache_dir)
    return ObjectModel(
        info=info,
        source="ycb",
        mass=info.mass,
        visual=(visual,),
        collision=collision,
        meshes={name: MeshAsset(mesh, tex)},
    )
