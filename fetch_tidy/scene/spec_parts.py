"""The parts of a FetchTidy scene's MuJoCo spec: the table, lights and scene cameras, the robot's
camera edits, the object meshes and textures as assets, and each object part as a geom."""

from __future__ import annotations

import mujoco
import numpy as np

from fetch_tidy import constants as C
from fetch_tidy.geometry import look_at_quat
from fetch_tidy.scene.object_model import Part
from fetch_tidy.scene.object_sets import ObjectLibrary
from fetch_tidy.scene.table import Table

#: Geom groups: shown in renders, collision geoms (shown where a model has no visual parts), hidden.
GROUP_SHOWN, GROUP_COLLISION, GROUP_HIDDEN = 1, 3, 5

_GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "mesh": mujoco.mjtGeom.mjGEOM_MESH,
}


def scene_camera_poses(table: Table) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Position and look-at target of the four fixed scene cameras and the render camera.

    ``front`` stands across the table facing the robot, ``top`` above the table's
    near edge looking down over the robot's head, ``left`` and ``right`` at the
    robot's left (+y) and right (-y) of the table.
    """
    cx, cy = table.center
    z = table.height
    target = np.array([cx, cy, z])
    d = 0.95
    return {
        "front": (np.array([cx + d, cy, z + 0.75]), target),
        "left": (np.array([cx, cy + d + 0.1, z + 0.75]), target),
        "top": (np.array([cx - 0.3, cy, z + 1.35]), target),
        "right": (np.array([cx, cy - d - 0.1, z + 0.75]), target),
        C.RENDER_CAMERA: (np.array([cx + 1.15, cy + 1.05, z + 0.95]), np.array([cx - 0.3, cy, z + 0.3])),
    }


def add_part(body: mujoco.MjsBody, part: Part, name: str, group: int, colliding: bool, material: str | None) -> None:
    g = body.add_geom()
    g.name = name
    g.type = _GEOM_TYPES[part.type]
    if part.size:
        g.size = list(part.size) + [0.0] * (3 - len(part.size))
    g.pos = list(part.pos)
    g.quat = list(part.quat)
    g.rgba = list(part.rgba)
    if part.mesh is not None:
        g.meshname = f"mesh/{part.mesh}"
    if material is not None:
        g.material = material
    g.group = group
    g.contype = 1 if colliding else 0
    g.conaffinity = 1 if colliding else 0
    g.mass = 0.0
    g.density = 0.0


def add_assets(spec: mujoco.MjSpec, library: ObjectLibrary) -> dict[str, str]:
    materials = {}
    for model in library.models.values():
        for key, asset in model.meshes.items():
            mesh = spec.add_mesh()
            mesh.name = f"mesh/{key}"
            mesh.file = str(asset.file)
            mesh.maxhullvert = 64  # collision hull only; the drawn mesh keeps every face
            if asset.texture is not None:
                tex = spec.add_texture()
                tex.name = f"tex/{key}"
                tex.type = mujoco.mjtTexture.mjTEXTURE_2D
                tex.file = str(asset.texture)
                mat = spec.add_material()
                mat.name = f"mat/{key}"
                mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
                mat.specular = 0.2
                mat.shininess = 0.2
                materials[key] = mat.name
    return materials


def add_environment(spec: mujoco.MjSpec, table: Table) -> None:
    wb = spec.worldbody
    floor = wb.add_geom()
    floor.name = "floor"
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = [4.0, 4.0, 0.1]
    floor.rgba = [0.42, 0.40, 0.38, 1.0]
    tbody = wb.add_body()
    tbody.name = "table"
    tbody.pos = [table.center[0], table.center[1], table.height / 2]
    top = tbody.add_geom()
    top.name = "table_top"
    top.type = mujoco.mjtGeom.mjGEOM_BOX
    top.size = [table.half_size[0], table.half_size[1], table.height / 2]
    top.rgba = [0.62, 0.47, 0.33, 1.0]
    for name, direction, diffuse in (("key_light", [-0.3, 0.2, -1.0], 0.7), ("fill_light", [0.4, -0.5, -0.6], 0.3)):
        light = wb.add_light()
        light.name = name
        light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
        light.pos = [table.center[0], table.center[1], 3.0]
        light.dir = direction
        light.diffuse = [diffuse] * 3
        light.specular = [0.1] * 3
        light.castshadow = False
    sky = spec.add_texture()
    sky.name = "sky"
    sky.type = mujoco.mjtTexture.mjTEXTURE_SKYBOX
    sky.builtin = mujoco.mjtBuiltin.mjBUILTIN_GRADIENT
    sky.rgb1 = [0.78, 0.82, 0.88]
    sky.rgb2 = [0.35, 0.38, 0.42]
    sky.width = sky.height = 64
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.25, 0.25, 0.25]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    for name, (pos, target) in scene_camera_poses(table).items():
        cam = wb.add_camera()
        cam.name = name
        cam.pos = list(pos)
        cam.quat = list(look_at_quat(pos, target))
        cam.fovy = 50.0 if name != C.RENDER_CAMERA else 55.0


def edit_robot_cameras(spec: mujoco.MjSpec) -> None:
    for cam in list(spec.cameras):
        if cam.name == "head_camera_rgb":
            cam.name = C.HEAD_CAMERA
            cam.fovy = 55.0
        elif cam.name == "gripper_camera_rgb":
            cam.name = C.GRIPPER_CAMERA
        else:
            spec.delete(cam)
