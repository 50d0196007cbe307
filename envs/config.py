"""Configuration of FetchTidy-v0: one frozen dataclass, validated on construction."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fetch_tidy import checks
from fetch_tidy import constants as C
from fetch_tidy.errors import ConfigError, UnknownSettingError
from fetch_tidy.scene.builder import MAX_RENDER_SIZE, TIMESTEP
from fetch_tidy.scene.catalog import OBJECT_NAMES, validate_names
from fetch_tidy.scene.object_sets import OBJECT_SETS
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import TidyStyle

#: Objects the default episodes leave out, and why; they stay available through ``objects=``.
HARD_OBJECTS: dict[str, str] = {
    "002_master_chef_can": "its 10.0 cm diameter leaves 0.9 mm a side between the fully open finger pads "
    "(10.18 cm); forced grasps got it to its goal on 0 of 10 tables (RESULTS.md, 'The master chef can')",
    "035_power_drill": "it is held by its handle and measured on its own (RESULTS.md, 'The power drill in the "
    "draw'); the default draw stays the eight objects the shipped weights and the reported suites use",
}
#: Objects the default episodes draw from: every object the robot handles.
DEFAULT_OBJECTS: tuple[str, ...] = tuple(n for n in OBJECT_NAMES if n not in HARD_OBJECTS)
CONTROL_MODES = ("joint", "ee")
REWARD_TYPES = ("sparse", "dense")
ARM_STARTS = ("auto", "tucked", "ready")
IMAGE_MODALITIES = ("rgb", "depth", "segmentation")
#: Most physics steps per env step: one second of simulated time (a step must return).
MAX_SUBSTEPS = 500
#: Most physics steps a reset may settle for: 200 simulated seconds.
MAX_SETTLE_STEPS = 100_000


@dataclass(frozen=True)
class FetchTidyConfig:
    """Every setting of FetchTidy-v0; pass any field to ``gymnasium.make`` as a keyword.

    Attributes:
        objects: object classes episodes draw from (with repeats).
        min_objects / max_objects: objects per episode, drawn uniformly; ``max_objects``
            is also the padded size of goal vectors.
        object_set: ``"auto"``, ``"ycb"`` or ``"proxy"`` (see README).
        ycb_dir: YCB folder; None reads ``$FETCH_TIDY_YCB_DIR`` or the download cache.
        cache_dir: cache of processed assets; None for the default (``$FETCH_TIDY_CACHE``).
        texture_size: longest side of object textures, pixels.
        mesh_faces: triangles per drawn YCB mesh (decimated once and cached; 0: the full 16k-face meshes).
        control: ``"joint"`` (torso + arm position targets + gripper) or ``"ee"``
            (delta xyz + gripper through differential IK).
        arm_start: arm pose at reset: ``"tucked"`` (Fetch's tuck, out of the cameras' way),
            ``"ready"`` (gripper pointing down 30 cm above the table's near part) or ``"auto"``
            (ready in ``ee`` mode, tucked in ``joint`` mode).
        n_substeps: physics steps (of 2 ms) per env step; 20 gives 25 Hz control.
        ee_step: metres per unit of ``ee`` action.
        distance_threshold: an object is placed within this distance of its goal, metres.
        reward_type: ``"sparse"`` (0 if all placed else -1) or ``"dense"`` (minus the summed distances).
        image_obs: image keys added to observations, from ``rgb``, ``depth``, ``segmentation``.
        obs_camera / obs_size: camera and (width, height) of image observations.
        render_camera / render_size: camera and (width, height) of ``render()``.
        allow_toppled: keep objects that land on their side in messy scenes.
        settle_max_steps / settle_speed: settling stops when every object moves slower than
            ``settle_speed`` m/s, or after this many physics steps.
        table / tidy_style: table geometry and spacing of the canonical tidy layout.
    """

    objects: tuple[str, ...] = DEFAULT_OBJECTS
    min_objects: int = 4
    max_objects: int = 8
    object_set: str = "auto"
    ycb_dir: str | Path | None = None
    cache_dir: str | Path | None = None
    texture_size: int = 1024
    mesh_faces: int = 2000
    control: str = "joint"
    arm_start: str = "auto"
    n_substeps: int = 20
    ee_step: float = 0.05
    distance_threshold: float = 0.03
    reward_type: str = "sparse"
    image_obs: tuple[str, ...] = ()
    obs_camera: str = C.HEAD_CAMERA
    obs_size: tuple[int, int] = (128, 96)
    render_camera: str = C.RENDER_CAMERA
    render_size: tuple[int, int] = (640, 480)
    allow_toppled: bool = False
    settle_max_steps: int = 400
    settle_speed: float = 0.02
    table: Table = field(default_factory=Table)
    tidy_style: TidyStyle = field(default_factory=TidyStyle)

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        put("objects", validate_names(checks.sequence("objects", self.objects, "('003_cracker_box',)")))
        put("image_obs", checks.sequence("image_obs", self.image_obs, "('rgb', 'depth')"))
        for m in self.image_obs:
            checks.choice("image_obs entry", m, IMAGE_MODALITIES)
        put("min_objects", checks.integer("min_objects", self.min_objects, 1, 10))
        put("max_objects", checks.integer("max_objects", self.max_objects, 1, 10))
        if self.min_objects > self.max_objects:
            raise ConfigError(
                f"min_objects={self.min_objects}, max_objects={self.max_objects}; need 1 <= min <= max <= 10"
            )
        checks.choice("object_set", self.object_set, OBJECT_SETS)
        checks.choice("control", self.control, CONTROL_MODES)
        checks.choice("reward_type", self.reward_type, REWARD_TYPES)
        checks.choice("arm_start", self.arm_start, ARM_STARTS)
        checks.choice("obs_camera", self.obs_camera, C.CAMERAS)
        checks.choice("render_camera", self.render_camera, C.CAMERAS)
        for label in ("ycb_dir", "cache_dir"):
            value = getattr(self, label)
            if value is not None and not isinstance(value, (str, Path)):
                raise ConfigError(f"{label}={value!r}; must be a folder path (str or pathlib.Path) or None")
        put("n_substeps", checks.integer("n_substeps", self.n_substeps, 1, MAX_SUBSTEPS))
        put("obs_size", checks.size("obs_size", self.obs_size, MAX_RENDER_SIZE))
        put("render_size", checks.size("render_size", self.render_size, MAX_RENDER_SIZE))
        put("texture_size", checks.integer("texture_size", self.texture_size, 1, 8192))
        put("mesh_faces", checks.integer("mesh_faces", self.mesh_faces, 0, 1_000_000))
        put("ee_step", checks.real("ee_step", self.ee_step, hi=0.5, positive=True))
        put("distance_threshold", checks.real("distance_threshold", self.distance_threshold, hi=1.0, positive=True))
        put("allow_toppled", checks.boolean("allow_toppled", self.allow_toppled))
        put("settle_max_steps", checks.integer("settle_max_steps", self.settle_max_steps, 0, MAX_SETTLE_STEPS))
        put("settle_speed", checks.real("settle_speed", self.settle_speed, hi=1.0, positive=True))
        if not isinstance(self.table, Table):
            raise ConfigError(f"table={self.table!r}; must be a fetch_tidy.scene.table.Table")
        if not isinstance(self.tidy_style, TidyStyle):
            raise ConfigError(f"tidy_style={self.tidy_style!r}; must be a fetch_tidy.scene.tidy.TidyStyle")

    @property
    def control_dt(self) -> float:
        """Seconds of simulated time per env step."""
        return self.n_substeps * TIMESTEP

    @classmethod
    def from_kwargs(cls, base: FetchTidyConfig | None = None, **kwargs: Any) -> FetchTidyConfig:
        """``base`` (default settings if None) with ``kwargs`` replaced; unknown names are an error."""
        if base is not None and not isinstance(base, cls):
            raise ConfigError(f"config={base!r:.60}; must be a FetchTidyConfig (or None, with settings as keywords)")
        base = base or cls()
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(kwargs) - known)
        if unknown:
            # Python's own wording for an unexpected keyword, which wrappers such as TorchRL's GymEnv look for.
            raise UnknownSettingError(
                f"FetchTidyEnv got an unexpected keyword argument {unknown[0]!r}: unknown FetchTidy setting(s) "
                f"{unknown}; settings: {', '.join(sorted(known))}"
            )
        return dataclasses.replace(base, **kwargs)
