"""Build the MuJoCo model of a FetchTidy scene: Fetch, table, object slots, lights and cameras.

The model is compiled once. It has ``max_objects`` object *slots*; each slot
body carries the geoms of every object class in the library, and
:meth:`Scene.assign` switches a slot to one class (or parks it, hidden and
without collisions, off the table) by editing model fields, so episodes with
different objects never recompile.

Segmentation ids (``fetch_tidy.scene.catalog.SEG_BACKGROUND`` and friends): class ids are 0
background, 1 table, 2 robot, then ``3 + catalogue class id``; instance ids
are 0 background, 1 table, 2 robot, then ``3 + slot index``.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
import numpy.typing as npt

from fetch_tidy import constants as C
from fetch_tidy.errors import ConfigError
from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT, SEG_ROBOT, SEG_TABLE
from fetch_tidy.scene.fetch_robot import fetch_spec
from fetch_tidy.scene.geom_points import body_points
from fetch_tidy.scene.object_model import ObjectModel
from fetch_tidy.scene.object_sets import ObjectLibrary
from fetch_tidy.scene.spec_parts import (
    GROUP_COLLISION,
    GROUP_HIDDEN,
    GROUP_SHOWN,
    add_assets,
    add_environment,
    add_part,
    edit_robot_cameras,
)
from fetch_tidy.scene.table import Table

TIMESTEP = 0.002
#: Largest (width, height) any camera of a scene renders at (the off-screen buffer).
MAX_RENDER_SIZE = (1920, 1440)

#: Tucked arm (Fetch's own tuck pose, the wrist flexed 0.04 rad less: at 1.66 the gripper's hull
#: dips 2.6 mm into the torso's and stands pressed against it) and head looking down at the table.
HOME_QPOS: dict[str, float] = {
    C.TORSO_JOINT: 0.05,
    C.ARM_JOINTS[0]: 1.32,
    C.ARM_JOINTS[1]: 1.40,
    C.ARM_JOINTS[2]: -0.2,
    C.ARM_JOINTS[3]: 1.72,
    C.ARM_JOINTS[4]: 0.0,
    C.ARM_JOINTS[5]: 1.62,
    C.ARM_JOINTS[6]: 0.0,
    C.HEAD_JOINTS[0]: 0.0,
    C.HEAD_JOINTS[1]: 0.9,
    C.FINGER_JOINTS[0]: C.FINGER_OPEN,
    C.FINGER_JOINTS[1]: C.FINGER_OPEN,
}


@dataclass
class Scene:
    """A compiled scene and every id the env needs, resolved once.

    Attributes:
        model: the compiled model (fields of the object slots change in :meth:`assign`).
        library: where the object models came from.
        table: table geometry.
        max_objects: number of object slots.
        classes: object names a slot can take, in library order.
        qpos_planning / dof_planning: qpos / dof addresses of torso + arm joints (8,).
        qpos_fingers / dof_fingers: addresses of the two finger joints (2,).
        qpos_head: addresses of head pan/tilt (2,).
        act_planning / act_head / act_fingers: actuator ids.
        grip_site: id of the grip site.
        slot_bodies: body id per slot (max_objects,).
        slot_qpos / slot_dof: first qpos / dof address of each slot's free joint.
        slot_welds: id of the (normally inactive) gripper-to-slot weld per slot.
        seg_class / seg_instance: per-geom segmentation ids (ngeom,), for objects those of the slot's class.
        camera_ids: camera name -> id.
        home_qpos: full qpos of the home pose with every slot parked.
    """

    model: mujoco.MjModel
    library: ObjectLibrary
    table: Table
    max_objects: int
    classes: tuple[str, ...]
    qpos_planning: npt.NDArray[np.int64]
    dof_planning: npt.NDArray[np.int64]
    qpos_fingers: npt.NDArray[np.int64]
    dof_fingers: npt.NDArray[np.int64]
    qpos_head: npt.NDArray[np.int64]
    act_planning: npt.NDArray[np.int64]
    act_head: npt.NDArray[np.int64]
    act_fingers: npt.NDArray[np.int64]
    grip_site: int
    slot_bodies: npt.NDArray[np.int64]
    slot_qpos: npt.NDArray[np.int64]
    slot_dof: npt.NDArray[np.int64]
    slot_welds: npt.NDArray[np.int64]
    seg_class: npt.NDArray[np.int32]
    seg_instance: npt.NDArray[np.int32]
    camera_ids: dict[str, int]
    home_qpos: npt.NDArray[np.float64]
    _shown: list[dict[str, npt.NDArray[np.int64]]] = field(repr=False, default_factory=list)
    _colliding: list[dict[str, npt.NDArray[np.int64]]] = field(repr=False, default_factory=list)
    _inertial: dict[str, tuple[float, np.ndarray, np.ndarray]] = field(repr=False, default_factory=dict)
    slot_class: list[str | None] = field(default_factory=list)

    def park_pose(self, slot: int) -> np.ndarray:
        """Free-joint pose (7,) where an unused slot waits, far from the table."""
        return np.array([-2.0 - 0.4 * slot, 3.0, 0.5, 1.0, 0.0, 0.0, 0.0])

    def assign(self, slot: int, name: str | None) -> None:
        """Give ``slot`` the class ``name`` (shown, colliding, with its mass) or park it (None)."""
        m = self.model
        for cls in self.classes:
            on = cls == name
            m.geom_group[self._shown[slot][cls]] = GROUP_SHOWN if on else GROUP_HIDDEN
            m.geom_contype[self._colliding[slot][cls]] = 1 if on else 0
            m.geom_conaffinity[self._colliding[slot][cls]] = 1 if on else 0
        b = self.slot_bodies[slot]
        if name is None:
            m.body_gravcomp[b] = 1.0
            m.body_mass[b] = 0.1
        else:
            mass, ipos, inertia = self._inertial[name]
            m.body_gravcomp[b] = 0.0
            m.body_mass[b] = mass
            # The collision BVH of a body is stored in its inertial frame: move it with the frame.
            adr, num = m.body_bvhadr[b], m.body_bvhnum[b]
            m.bvh_aabb[adr : adr + num, :3] -= ipos - m.body_ipos[b]
            m.body_ipos[b] = ipos
            m.body_inertia[b] = inertia
        self.slot_class[slot] = name

    def class_points(self, name: str) -> npt.NDArray[np.float64]:
        """Points (N, 3) in the body frame (footprint centre, on the table) whose convex hull holds
        every drawn geom of class ``name``: mesh vertices, primitive corners."""
        if name not in self.classes:
            raise ConfigError(f"unknown class {name!r}; this scene holds {', '.join(self.classes)}")
        return body_points(self.model, [int(g) for g in self._shown[0][name]])

    def believed(self, names: Sequence[str]) -> Scene:
        """A copy of this scene, with its own model, holding ``names`` in the first slots and the
        rest parked: the world as an agent believes it, for its collision checks."""
        if len(names) > self.max_objects:
            raise ConfigError(f"{len(names)} objects; this scene has {self.max_objects} slots")
        out = dataclasses.replace(self, model=copy.deepcopy(self.model), slot_class=list(self.slot_class))
        for slot in range(self.max_objects):
            out.assign(slot, names[slot] if slot < len(names) else None)
        return out


def _box_inertia(mass: float, half: npt.ArrayLike) -> npt.NDArray[np.float64]:
    x, y, z = (2 * np.asarray(half, dtype=np.float64)) ** 2
    return mass * np.array([y + z, x + z, x + y]) / 12


def _inertial(model: ObjectModel) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and diagonal inertia of an object: a solid box of its footprint and
    height, or for a concave object the union of its collision boxes (of even density)."""
    m = model.mass
    if not model.info.concave:
        hx, hy = model.info.half_extents
        h = model.info.height
        return m, np.array([0.0, 0.0, h / 2]), _box_inertia(m, (hx, hy, h / 2))
    boxes = [(np.array(p.pos), np.array(p.size)) for p in model.collision if p.type == "box"]
    volumes = np.array([np.prod(2 * half) for _, half in boxes])
    masses = m * volumes / volumes.sum()
    com = sum(w * c for w, (c, _) in zip(masses, boxes, strict=True)) / m
    inertia = np.zeros(3)
    for w, (c, half) in zip(masses, boxes, strict=True):
        d = c - com
        inertia += _box_inertia(w, half) + w * (d @ d - d**2)  # parallel axes, diagonal terms
    return m, com, inertia


def build_scene(
    library: ObjectLibrary, table: Table, max_objects: int, max_render_size: tuple[int, int] = MAX_RENDER_SIZE
) -> Scene:
    """Build and compile the scene.

    Args:
        library: object models; every slot can take any of them.
        table: table geometry.
        max_objects: number of object slots (1-10).
        max_render_size: largest (width, height) any camera will render at.
    """
    if not 1 <= max_objects <= 10:
        raise ConfigError(f"max_objects={max_objects}; allowed: 1 to 10")
    spec = fetch_spec()
    spec.compiler.alignfree = False  # body frame = footprint centre, as Scene.assign relies on
    _set_options(spec, max_render_size)
    edit_robot_cameras(spec)
    add_environment(spec, table)
    materials = add_assets(spec, library)
    classes = tuple(library.models)
    for slot in range(max_objects):
        _add_slot(spec, slot, library, materials)
    model = spec.compile()
    return _index(model, library, table, max_objects, classes)


def _set_options(spec: mujoco.MjSpec, max_render_size: tuple[int, int]) -> None:
    """The physics and rendering options of every scene."""
    spec.option.timestep = TIMESTEP
    # Full implicit: implicitfast blew up on objects the arm sets spinning (random-action rollouts).
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICIT
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    # Objects at rest sleep (MuJoCo's islands): no dynamics or contacts of their own until an awake
    # body touches them, a force acts on them or their pose is set. Most of an episode the arm
    # moves one object while the rest stand still.
    spec.option.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    # Below 3 mm/s (rad/s) for a few steps: a tall box can keep rocking on its corners at 1-3 mm/s
    # for as long as it stands (MuJoCo's default 1 mm/s never lets it sleep).
    spec.option.sleep_tolerance = 3e-3
    spec.visual.global_.offwidth = int(max_render_size[0])
    spec.visual.global_.offheight = int(max_render_size[1])
    spec.visual.quality.shadowsize = 0


def _add_slot(spec: mujoco.MjSpec, slot: int, library: ObjectLibrary, materials: dict[str, str]) -> None:
    """Object slot ``slot``: a free body with the parts of every class (switched by :meth:`Scene.assign`)
    and its attach weld."""
    body = spec.worldbody.add_body()
    body.name = f"object{slot}"
    body.add_freejoint().name = f"object{slot}:joint"
    # Inertials change per episode (Scene.assign): no "simple body" shortcuts, and a
    # typical object's inertia at compile time so the solver's scaling fits real objects.
    body.simple = 0
    body.explicitinertial = True
    body.mass = 0.4
    body.ipos = [0.0, 0.0, 0.05]
    body.inertia = [1e-3, 1e-3, 1e-3]
    for cls, model in library.models.items():
        for k, part in enumerate(model.visual):
            add_part(body, part, f"object{slot}/{cls}/visual{k}", GROUP_HIDDEN, False, materials.get(part.mesh or ""))
        shown_group = GROUP_COLLISION if model.visual else GROUP_HIDDEN
        for k, part in enumerate(model.collision):
            # Compiled colliding so MuJoCo's per-body collision masks include them; assign() switches them.
            add_part(body, part, f"object{slot}/{cls}/collision{k}", shown_group, True, None)
    # A weld from the gripper to the slot, off unless grasp="attach" turns it on while held.
    weld = spec.add_equality()
    weld.name = f"attach{slot}"
    weld.type = mujoco.mjtEq.mjEQ_WELD
    weld.objtype = mujoco.mjtObj.mjOBJ_BODY
    weld.name1 = C.GRIPPER_BODY
    weld.name2 = body.name
    weld.active = False


def _ids(model: mujoco.MjModel, kind: mujoco.mjtObj, names: tuple[str, ...]) -> npt.NDArray[np.int64]:
    return np.array([mujoco.mj_name2id(model, kind, n) for n in names], dtype=np.int64)


def _index(
    model: mujoco.MjModel, library: ObjectLibrary, table: Table, max_objects: int, classes: tuple[str, ...]
) -> Scene:
    J = mujoco.mjtObj.mjOBJ_JOINT
    jp = _ids(model, J, C.PLANNING_JOINTS)
    jf = _ids(model, J, C.FINGER_JOINTS)
    jh = _ids(model, J, C.HEAD_JOINTS)
    A = mujoco.mjtObj.mjOBJ_ACTUATOR
    slot_bodies = _ids(model, mujoco.mjtObj.mjOBJ_BODY, tuple(f"object{i}" for i in range(max_objects)))
    slot_joints = _ids(model, J, tuple(f"object{i}:joint" for i in range(max_objects)))
    seg_class, seg_instance, shown_a, colliding_a = _geom_ids(model, library, max_objects)
    cams = {model.camera(i).name: i for i in range(model.ncam)}
    scene = Scene(
        model=model,
        library=library,
        table=table,
        max_objects=max_objects,
        classes=classes,
        qpos_planning=model.jnt_qposadr[jp].astype(np.int64),
        dof_planning=model.jnt_dofadr[jp].astype(np.int64),
        qpos_fingers=model.jnt_qposadr[jf].astype(np.int64),
        dof_fingers=model.jnt_dofadr[jf].astype(np.int64),
        qpos_head=model.jnt_qposadr[jh].astype(np.int64),
        act_planning=_ids(model, A, C.PLANNING_JOINTS),
        act_head=_ids(model, A, C.HEAD_JOINTS),
        act_fingers=_ids(model, A, C.FINGER_JOINTS),
        grip_site=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, C.GRIP_SITE),
        slot_bodies=slot_bodies,
        slot_qpos=model.jnt_qposadr[slot_joints].astype(np.int64),
        slot_dof=model.jnt_dofadr[slot_joints].astype(np.int64),
        slot_welds=_ids(model, mujoco.mjtObj.mjOBJ_EQUALITY, tuple(f"attach{i}" for i in range(max_objects))),
        seg_class=seg_class,
        seg_instance=seg_instance,
        camera_ids=cams,
        home_qpos=np.zeros(model.nq),
        _shown=shown_a,
        _colliding=colliding_a,
        _inertial={n: _inertial(m) for n, m in library.models.items()},
        slot_class=[None] * max_objects,
    )
    scene.home_qpos = _home(scene)
    return scene


def _geom_ids(
    model: mujoco.MjModel, library: ObjectLibrary, max_objects: int
) -> tuple[
    npt.NDArray[np.int32],
    npt.NDArray[np.int32],
    list[dict[str, npt.NDArray[np.int64]]],
    list[dict[str, npt.NDArray[np.int64]]],
]:
    """Per geom its segmentation class and instance; per slot and class the geoms shown and colliding."""
    seg_class = np.zeros(model.ngeom, np.int32)
    seg_instance = np.zeros(model.ngeom, np.int32)
    shown: list[dict[str, list[int]]] = [{} for _ in range(max_objects)]
    colliding: list[dict[str, list[int]]] = [{} for _ in range(max_objects)]
    for g in range(model.ngeom):
        name = model.geom(g).name
        body_name = model.body(model.geom_bodyid[g]).name
        if body_name.startswith(C.PREFIX):
            seg_class[g] = seg_instance[g] = SEG_ROBOT
        elif name == "table_top":
            seg_class[g] = seg_instance[g] = SEG_TABLE
        elif name.startswith("object"):
            slot_s, cls, part = name.split("/")
            slot = int(slot_s[len("object") :])
            seg_class[g] = SEG_FIRST_OBJECT + OBJECT_NAMES.index(cls)
            seg_instance[g] = SEG_FIRST_OBJECT + slot
            model_has_visual = bool(library.models[cls].visual)
            if part.startswith("visual") or not model_has_visual:
                shown[slot].setdefault(cls, []).append(g)
            if part.startswith("collision"):
                colliding[slot].setdefault(cls, []).append(g)
    shown_a = [{k: np.asarray(v, np.int64) for k, v in d.items()} for d in shown]
    colliding_a = [{k: np.asarray(v, np.int64) for k, v in d.items()} for d in colliding]
    return seg_class, seg_instance, shown_a, colliding_a


def _home(scene: Scene) -> npt.NDArray[np.float64]:
    """The home pose's full qpos, every slot parked (and switched off)."""
    model = scene.model
    q = model.qpos0.copy()
    for name, v in HOME_QPOS.items():
        q[model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]] = v
    for i in range(scene.max_objects):
        q[scene.slot_qpos[i] : scene.slot_qpos[i] + 7] = scene.park_pose(i)
        scene.assign(i, None)
    return q
