"""How one object is put into a MuJoCo scene: its geoms, visual mesh and mass."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from fetch_tidy.scene.catalog import ObjectInfo

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
RGBA = tuple[float, float, float, float]


@dataclass(frozen=True)
class Part:
    """One geom of an object, in the object's body frame (metres, wxyz quaternion).

    Attributes:
        type: MuJoCo geom type name: ``box``, ``cylinder``, ``sphere``, ``capsule`` or ``mesh``.
        size: MuJoCo size vector for ``type`` (half sizes); empty for meshes.
        pos: position in the body frame.
        quat: orientation in the body frame.
        rgba: colour; ignored for textured meshes.
        mesh: for ``type == "mesh"``: key into :attr:`ObjectModel.meshes`.
    """

    type: str
    size: tuple[float, ...] = ()
    pos: Vec3 = (0.0, 0.0, 0.0)
    quat: Quat = (1.0, 0.0, 0.0, 0.0)
    rgba: RGBA = (0.5, 0.5, 0.5, 1.0)
    mesh: str | None = None


@dataclass(frozen=True)
class MeshAsset:
    """A mesh file (MuJoCo ``.msh``, ``.obj`` or ``.stl``) and its optional texture PNG."""

    file: Path
    texture: Path | None = None


@dataclass(frozen=True)
class ObjectModel:
    """Everything the scene builder needs to add one object class.

    Attributes:
        info: the catalogue entry of this class.
        source: ``"ycb"`` (real meshes) or ``"proxy"`` (procedural stand-in).
        mass: kilograms.
        visual: geoms that are drawn and never collide.
        collision: geoms that collide; drawn too when ``visual`` is empty.
        meshes: mesh assets named by the parts' ``mesh`` keys.
    """

    info: ObjectInfo
    source: str
    mass: float
    visual: tuple[Part, ...]
    collision: tuple[Part, ...]
    meshes: dict[str, MeshAsset]

    @property
    def name(self) -> str:
        """The YCB name of the object class."""
        return self.info.name
