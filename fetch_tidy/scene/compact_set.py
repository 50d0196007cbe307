"""The compact copy of the ten YCB objects shipped in the package, and the command that makes it.

``fetch-tidy assets compact --from YCB_DIR`` reads a full YCB folder (either
layout), loads each object exactly as the env does (collision shapes, masses,
footprint-centred frames), and writes a MuJoCo-layout folder: ``objects.json``,
``meshes/NAME.msh`` (the decimated visual meshes the env draws anyway) and
``textures/NAME.png`` (downscaled). The files are CC BY 4.0 (the YCB Object and
Model Set); the folder carries its credit in ``README.md``.
"""

from __future__ import annotations

import importlib.resources
import shutil
import tempfile
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from fetch_tidy.atomic import file_sha256, read_json, write_json, write_text
from fetch_tidy.errors import ObjectSetError
from fetch_tidy.scene.catalog import OBJECT_NAMES
from fetch_tidy.scene.ycb_folder import load_ycb_models, mismatches

#: Longest texture side of the shipped copy, pixels (the cameras see an object at tens of pixels).
COMPACT_TEXTURE_SIZE = 512
#: Triangles per shipped visual mesh (the env's default ``mesh_faces``).
COMPACT_MESH_FACES = 2000

CREDIT = """# YCB objects, compact copy (shipped with fetch-tidy)

Ten objects of the YCB Object and Model Set (Calli et al., "The YCB Object and
Model Set: Towards Common Benchmarks for Manipulation Research", ICAR 2015;
ycbbenchmarks.com), licensed under CC BY 4.0
(https://creativecommons.org/licenses/by/4.0/). Changes made: visual meshes
decimated to about {faces} triangles, textures downscaled to {size} px, each
body re-centred on its footprint; collision shapes fitted as fetch-tidy does.

Made with `fetch-tidy assets compact --from DIR` from a full YCB folder
(source: {source}). Each file's SHA-256 is in `objects.json`. Where the source
folder carried a licence of its own (a MuJoCo conversion of the meshes, such as
the YCB_sim project's, Apache License 2.0), it is copied beside this file as
`LICENSE`.
"""


def compact_dir() -> Path:
    """The compact YCB folder inside the installed package."""
    return Path(str(importlib.resources.files("fetch_tidy.assets") / "ycb"))


def make_compact_set(
    source: Path,
    out: Path,
    cache_dir: Path,
    texture_size: int = COMPACT_TEXTURE_SIZE,
    mesh_faces: int = COMPACT_MESH_FACES,
) -> dict[str, Any]:
    """Write the compact copy of the ten objects of ``source`` into ``out`` (replaced whole, atomically).

    Returns:
        The index written as ``objects.json``.

    Raises:
        ObjectSetError: ``source`` is not a YCB folder or lacks one of the ten objects.
    """
    source, out = Path(source).resolve(), Path(out)
    if out.resolve() == source:
        raise ObjectSetError(f"--out {out} is the source folder; write the compact copy elsewhere")
    models = load_ycb_models(source, OBJECT_NAMES, cache_dir, texture_size, mesh_faces)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}."))
    tmp.chmod(0o755)
    try:
        (tmp / "meshes").mkdir()
        (tmp / "textures").mkdir()
        objects = {name: _write_object(tmp, name, model, source) for name, model in models.items()}
        index = {
            "source": "YCB Object and Model Set (CC BY 4.0), compact copy made by fetch-tidy",
            "frame": "body origin at the object's bottom centre, z up; visual_offset places the mesh in that frame",
            "texture_size": texture_size,
            "mesh_faces": mesh_faces,
            "objects": objects,
        }
        write_json(tmp / "objects.json", index)
        write_text(tmp / "README.md", CREDIT.format(faces=mesh_faces, size=texture_size, source=source.name))
        if (source / "LICENSE").is_file():
            shutil.copyfile(source / "LICENSE", tmp / "LICENSE")
        _check_loads(tmp)
        if out.exists():
            old = out.with_name(f".{out.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            out.rename(old)
            tmp.rename(out)
            shutil.rmtree(old)
        else:
            tmp.rename(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return index


def _write_object(folder: Path, name: str, model: Any, source: Path) -> dict[str, Any]:
    """Copy one object's drawn mesh and texture into ``folder``; its ``objects.json`` entry."""
    visual, collision = model.visual[0], model.collision[0]
    asset = model.meshes[name]
    mesh, texture = f"meshes/{name}.msh", f"textures/{name}.png"
    if asset.texture is None:
        raise ObjectSetError(f"{name} in {source} has no texture")
    shutil.copyfile(asset.file, folder / mesh)
    shutil.copyfile(asset.texture, folder / texture)
    return {
        "mesh": mesh,
        "texture": texture,
        "visual_offset": {"pos": list(visual.pos), "quat": list(visual.quat)},
        "mass_kg": model.mass,
        # A concave object's boxes are made from its mesh when loaded, as from the full-size set.
        "collision": {"type": "mesh", "pos": list(visual.pos), "size": []}
        if model.info.concave
        else {"type": collision.type, "pos": list(collision.pos), "size": list(collision.size)},
        "footprint_centred": True,
        "sha256": {mesh: file_sha256(folder / mesh), texture: file_sha256(folder / texture)},
    }


def verify_compact_set(folder: Path) -> list[str]:
    """Files of ``folder`` whose SHA-256 differs from its ``objects.json`` (empty when all are intact)."""
    index = read_json(folder / "objects.json", "reinstall fetch-tidy or rebuild it with fetch-tidy assets compact")
    return [rel for entry in index["objects"].values() for rel in mismatches(folder, entry.get("sha256", {}))]


def _check_loads(folder: Path) -> None:
    """Compile a model holding every object of ``folder``: what is shipped must load in MuJoCo."""
    with tempfile.TemporaryDirectory() as cache:
        models = load_ycb_models(folder, OBJECT_NAMES, Path(cache), texture_size=4096, mesh_faces=0)
    spec = mujoco.MjSpec()
    for name, model in models.items():
        m = spec.add_mesh()
        m.name = name
        m.file = str(model.meshes[name].file)
    compiled = spec.compile()
    if not np.all(compiled.mesh_facenum > 0):
        raise ObjectSetError(f"a mesh of the compact copy in {folder} has no faces")
