"""FetchTidy-v0: a Fetch robot, a table and YCB objects to tidy, as a goal-conditioned Gymnasium env."""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from fetch_tidy import checks
from fetch_tidy import constants as C
from fetch_tidy.envs.config import IMAGE_MODALITIES, FetchTidyConfig
from fetch_tidy.envs.messy_start import draw_names, drop_objects, settle, unstable
from fetch_tidy.envs.rewards import compute_reward, goal_distances, reward_from_distances
from fetch_tidy.envs.spaces import action_space, check_render_mode, observation_space, ready_pose
from fetch_tidy.errors import ConfigError, InvalidActionError, SceneError
from fetch_tidy.geometry import relative_pose, yaw_quat
from fetch_tidy.motion.ik import TOP_DOWN_QUAT, ArmIK
from fetch_tidy.rendering import SceneRenderer
from fetch_tidy.scene.asset_cache import cache_folder
from fetch_tidy.scene.builder import MAX_RENDER_SIZE, Scene, build_scene
from fetch_tidy.scene.catalog import OBJECT_NAMES
from fetch_tidy.scene.fetch_robot import VELOCITY_LIMITS
from fetch_tidy.scene.object_sets import find_ycb_dir, load_library
from fetch_tidy.scene.tidy import oriented_extents, tidy_layout

log = logging.getLogger(__name__)

#: Keys ``reset(options=...)`` takes.
RESET_OPTIONS = ("objects", "n_objects")


class FetchTidyEnv(gym.Env):
    """Tidy a table: move every object to its place in the canonical tidy layout.

    Observations are a dict in the goal-conditioned convention:

    * ``observation`` (float64, 21 + 8 * max_objects): torso + arm joint positions (8)
      and velocities (8), finger positions (2), grip-site position (3, metres), then per
      object slot its pose (x, y, z, qw, qx, qy, qz) and a presence flag; absent slots are zeros.
    * ``achieved_goal`` / ``desired_goal`` (float64, 3 * max_objects): object positions
      (footprint centre at the bottom, metres) and their goals; absent slots are zeros in both.
    * ``rgb`` (H, W, 3 uint8), ``depth`` (H, W, 1 float32 metres), ``segmentation``
      (H, W, 2 int32: class id, instance id) when listed in ``image_obs``.

    Actions: ``joint`` mode, 9 values: torso + arm position targets within joint
    limits, then the gripper in [-1, 1] (-1 closed, 1 open); the controller moves
    its setpoints toward the targets no faster than the Fetch's joint speed limits
    (:data:`fetch_tidy.scene.fetch_robot.VELOCITY_LIMITS`); ``ee`` mode, 4 values
    in [-1, 1]: grip-site displacement (times ``ee_step`` metres) and the gripper,
    the gripper held pointing down. Control runs at ``1 / (n_substeps * 2 ms)`` Hz
    (25 Hz by default). Rewards come from :func:`compute_reward`.

    Args:
        render_mode: None or ``"rgb_array"``.
        config: settings; keyword arguments override its fields.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, render_mode: str | None = None, config: FetchTidyConfig | None = None, **kwargs: Any) -> None:
        check_render_mode(render_mode)
        self.config = cfg = FetchTidyConfig.from_kwargs(config, **kwargs)
        self.render_mode = render_mode
        self.metadata = {"render_modes": ["rgb_array"], "render_fps": round(1.0 / cfg.control_dt)}
        cache = cache_folder(cfg.cache_dir)
        ycb_dir = None if cfg.object_set == "proxy" else find_ycb_dir(cfg.ycb_dir, dict(os.environ), cache)
        library = load_library(cfg.object_set, cfg.objects, ycb_dir, cache, cfg.texture_size, cfg.mesh_faces)
        # Fail now, not at reset, when even the smallest objects cannot make a tidy table.
        smallest = min(cfg.objects, key=lambda n: oriented_extents(n)[2])
        try:
            tidy_layout([smallest] * cfg.min_objects, cfg.table, cfg.tidy_style)
        except SceneError as exc:
            raise SceneError(f"min_objects={cfg.min_objects} is impossible with these objects: {exc}") from None
        self.scene: Scene = build_scene(library, cfg.table, cfg.max_objects)
        self._ik: ArmIK | None = None
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        self._renderer: SceneRenderer | None = None
        n = cfg.max_objects
        m = self.model
        sc = self.scene
        self._ctrl_lo = m.actuator_ctrlrange[sc.act_planning, 0].copy()
        self._ctrl_hi = m.actuator_ctrlrange[sc.act_planning, 1].copy()
        self._home_qpos = sc.home_qpos.copy()
        if cfg.arm_start == "ready" or (cfg.arm_start == "auto" and cfg.control == "ee"):
            self._ik = ArmIK()
            self._home_qpos[sc.qpos_planning] = ready_pose(self._ik, cfg.table)
        # Every actuator holds its joint where the home pose puts it.
        self._home_ctrl = self._home_qpos[m.jnt_qposadr[m.actuator_trnid[:, 0]]]
        self._max_slew = np.array([VELOCITY_LIMITS[n] for n in C.PLANNING_JOINTS]) * cfg.control_dt
        self.observation_space = observation_space(cfg)
        self.action_space: spaces.Box = action_space(cfg, self._ctrl_lo, self._ctrl_hi)
        self.object_names: list[str] = []
        self._pose_idx = np.zeros((0, 7), np.int64)  # qpos indices (n_objects, 7) of the objects' poses
        self._position_idx = np.zeros(0, np.int64)  # the same of their positions, flat (3 * n_objects,)
        self._object_classes = np.full(n, -1, np.int64)
        self.goal_poses = np.zeros((0, 3))
        self._desired = np.zeros(3 * n)
        self._success: dict[str, Any] = {}
        log.info("FetchTidy-v0 built: object set %s, %d slots, control %s", library.describe(), n, cfg.control)

    # ----------------------------------------------------------------- episode
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Sample and settle a messy scene.

        Options:
            ``objects``: explicit list of object names for this episode (overrides the draw).
            ``n_objects``: object count for this episode (within the configured range).
        """
        super().reset(seed=seed)
        cfg = self.config
        if options is not None and not isinstance(options, Mapping):
            raise ConfigError(f"options={options!r:.60}; must be a dict (keys: {', '.join(RESET_OPTIONS)}) or None")
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ConfigError(f"reset options {unknown} are unknown; allowed: {', '.join(RESET_OPTIONS)}")
        for _ in range(20):
            names = draw_names(cfg, self.scene.classes, self.np_random, options)
            if drop_objects(cfg, self.scene, self.data, self.np_random, names, (self._home_qpos, self._home_ctrl)):
                try:  # a style that reads the scene lays out the objects where they settled
                    goals = tidy_layout(names, cfg.table, cfg.tidy_style, at=self._settled_xy(len(names)))
                except SceneError:
                    continue
                break
        else:
            raise SceneError(
                "could not settle a messy scene with every object upright on the table, and its tidy layout "
                "within reach, in 20 tries"
            )
        self.object_names = names
        self._pose_idx = self.scene.slot_qpos[: len(names), None] + np.arange(7)
        self._position_idx = self._pose_idx[:, :3].ravel()
        self._object_classes = np.full(cfg.max_objects, -1, np.int64)
        self._object_classes[: len(names)] = [OBJECT_NAMES.index(n) for n in names]
        self.goal_poses = goals
        self._desired = np.zeros(3 * cfg.max_objects)
        for i, (x, y, _) in enumerate(self.goal_poses):
            self._desired[3 * i : 3 * i + 3] = (x, y, cfg.table.height)
        self._evaluate()
        return self._obs(), self._info()

    def _settled_xy(self, n: int) -> npt.NDArray[np.float64]:
        """(x, y) of the first ``n`` slots' objects as they stand."""
        return np.array([self.data.qpos[a : a + 2] for a in self.scene.slot_qpos[:n]])

    def arrange(self, poses: npt.ArrayLike) -> None:
        """Stand this episode's objects upright at ``poses`` ((n, 3): x, y, yaw) and let them settle.

        The robot keeps its joints; e.g. ``env.arrange(env.goal_poses)`` makes the tidy twin of
        the messy scene (the dataset generator does this). Simulated time is not advanced.
        """
        self._needs_reset("arrange")
        n = len(self.object_names)
        try:
            p = np.asarray(poses, dtype=np.float64)
        except (TypeError, ValueError):
            raise SceneError(
                f"arrange() needs finite (x, y, yaw) for each of the {n} objects; got {poses!r:.60}"
            ) from None
        if p.shape != (n, 3) or not np.isfinite(p).all():
            raise SceneError(f"arrange() needs finite (x, y, yaw) for each of the {n} objects; got shape {p.shape}")
        d, t = self.data, self.config.table
        time0 = d.time
        d.qvel[:] = 0.0
        for slot, (x, y, yaw) in enumerate(p):
            a = self.scene.slot_qpos[slot]
            d.qpos[a : a + 3] = (x, y, t.height + 0.003)
            d.qpos[a + 3 : a + 7] = yaw_quat(yaw)
        mujoco.mj_forward(self.model, d)
        settle(self.config, self.scene, self.data, n)
        d.time = time0
        self._evaluate()

    def step(self, action: npt.ArrayLike) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """Apply one action for ``n_substeps`` physics steps."""
        self._needs_reset("step")
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise InvalidActionError(
                f"action={action!r:.60} is not numbers; expected {self.action_space.shape} floats "
                f"({self.config.control} mode)"
            ) from None
        if a.shape != self.action_space.shape:
            raise InvalidActionError(
                f"action shape {a.shape}; expected {self.action_space.shape} ({self.config.control} mode)"
            )
        if not np.isfinite(a).all():
            raise InvalidActionError(f"action holds NaN or infinity: {a.tolist()}")
        # np.minimum(np.maximum(...)): np.clip's result (the action is finite) without its wrapper.
        a = np.minimum(np.maximum(a, self.action_space.low), self.action_space.high)
        sc, d = self.scene, self.data
        target = a[:8] if self.config.control == "joint" else self._ee_targets(a[:3])
        current = d.ctrl[sc.act_planning]
        d.ctrl[sc.act_planning] = current + np.minimum(np.maximum(target - current, -self._max_slew), self._max_slew)
        d.ctrl[sc.act_fingers] = (a[-1] + 1.0) / 2.0 * C.FINGER_OPEN
        mujoco.mj_step(self.model, d, nstep=self.config.n_substeps)
        reason = unstable(self.data)
        self._evaluate()
        obs = self._obs()
        info = self._info()
        truncated = reason is not None
        if truncated:
            info["unstable"] = reason
            log.warning("episode truncated: %s", reason)
        reward = float(
            reward_from_distances(self._success["distances"], self.config.distance_threshold, self.config.reward_type)
        )
        return obs, reward, False, truncated, info

    def attach(self, slot: int | None) -> None:
        """Weld the object in ``slot`` to the gripper where it is now, or release every weld (None).

        The comparison mode ``grasp="attach"`` of the agents uses this, as the thesis
        attached objects to the hand in Gazebo; physical grasping never calls it.
        """
        sc, m, d = self.scene, self.model, self.data
        if slot is not None:
            self._needs_reset("attach")
            slot = checks.integer("attach slot", slot)
            if not 0 <= slot < len(self.object_names):
                raise SceneError(f"attach(slot={slot}); this episode has slots 0 to {len(self.object_names) - 1}")
        d.eq_active[sc.slot_welds] = 0
        if slot is None:
            return
        g = m.body(C.GRIPPER_BODY).id
        b = sc.slot_bodies[slot]
        rel_pos, rel_quat = relative_pose(d.xpos[g], d.xquat[g], d.xpos[b], d.xquat[b])
        e = sc.slot_welds[slot]
        m.eq_data[e, :3] = 0.0  # anchor at body2's origin
        m.eq_data[e, 3:6] = rel_pos
        m.eq_data[e, 6:10] = rel_quat
        m.eq_data[e, 10] = 1.0
        d.eq_active[e] = 1

    def _needs_reset(self, what: str) -> None:
        """Refuse ``what`` before the first :meth:`reset` (there is no episode yet)."""
        if not self._success:
            raise ResetNeeded(f"{what}() before reset(): call env.reset() first")

    def object_poses(self) -> npt.NDArray[np.float64]:
        """Simulator truth: pose (x, y, z, qw, qx, qy, qz) of every object of this episode, (n, 7).

        For oracle agents and evaluation; agents that perceive must not read it.
        """
        return self.data.qpos[self._pose_idx].copy()

    def _ee_targets(self, delta: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        if self._ik is None:
            self._ik = ArmIK()
        sc, d, cfg = self.scene, self.data, self.config
        q = d.qpos[sc.qpos_planning]
        target = d.site_xpos[sc.grip_site] + delta * cfg.ee_step
        vel = self._ik.velocity(q, target, TOP_DOWN_QUAT, cfg.control_dt)
        return np.clip(q + vel * cfg.control_dt, self._ctrl_lo, self._ctrl_hi)

    # ------------------------------------------------------------- observation
    def _achieved(self) -> npt.NDArray[np.float64]:
        out = np.zeros(3 * self.config.max_objects)
        out[: len(self._position_idx)] = self.data.qpos[self._position_idx]
        return out

    def _evaluate(self) -> None:
        """Compute success once per step; reward and info read it."""
        achieved = self._achieved()
        dist = goal_distances(achieved, self._desired)
        placed = dist <= self.config.distance_threshold
        n = len(self.object_names)
        self._success = {
            "achieved": achieved,
            "distances": dist,
            "placed": placed,
            "is_success": bool(placed[:n].all()) if n else False,
        }

    def _obs(self) -> dict[str, Any]:
        sc, d, n = self.scene, self.data, self.config.max_objects
        objs = np.zeros((n, 8))
        k = len(self._pose_idx)
        objs[:k, :7] = d.qpos[self._pose_idx]
        objs[:k, 7] = 1.0
        fingers = d.qpos[sc.qpos_fingers]
        observation = np.concatenate(
            [d.qpos[sc.qpos_planning], d.qvel[sc.dof_planning], fingers, d.site_xpos[sc.grip_site], objs.ravel()]
        )
        obs: dict[str, Any] = {
            "observation": observation,
            "achieved_goal": self._success["achieved"].copy(),
            "desired_goal": self._desired.copy(),
        }
        if self.config.image_obs:
            w, h = self.config.obs_size
            images = self.render_images(self.config.obs_camera, w, h, self.config.image_obs)
            if "depth" in images:
                images["depth"] = images["depth"][..., None]
            if "segmentation" in images:
                images["segmentation"] = np.stack(images["segmentation"], axis=-1)
            obs.update(images)
        return obs

    def _info(self) -> dict[str, Any]:
        """Fixed-size info (vector envs stack it): arrays have one entry per slot, padding slots last.

        ``placed`` / ``distances``: per slot (padding slots count as placed at distance 0, as in
        :func:`compute_reward`); ``object_classes``: catalogue class id per slot, -1 for padding.
        """
        s = self._success
        return {
            "is_success": s["is_success"],
            "placed": s["placed"].copy(),
            "distances": s["distances"].copy(),
            "n_objects": len(self.object_names),
            "object_classes": self._object_classes.copy(),
            "object_set": self.scene.library.kind,
        }

    def compute_reward(
        self, achieved_goal: npt.ArrayLike, desired_goal: npt.ArrayLike, info: Any
    ) -> npt.NDArray[np.float64]:
        """Vectorised reward for HER-style relabelling; ``info`` is unused (the goals say everything)."""
        cfg = self.config
        return compute_reward(achieved_goal, desired_goal, cfg.distance_threshold, cfg.reward_type, cfg.max_objects)

    # --------------------------------------------------------------- rendering
    @property
    def renderer(self) -> SceneRenderer:
        """The off-screen renderer, created on first use."""
        if self._renderer is None:
            self._renderer = SceneRenderer(self.model, self.scene.seg_class, self.scene.seg_instance)
        return self._renderer

    def render_images(
        self, camera: str, width: int, height: int, modalities: tuple[str, ...] = ("rgb",)
    ) -> dict[str, Any]:
        """Render ``camera`` at ``width`` x ``height``: ``rgb`` (H, W, 3) uint8, ``depth`` (H, W) float32
        metres (from the same pass), ``segmentation`` a pair of (H, W) int32 (class ids, instance ids)."""
        modalities = checks.sequence("modalities", modalities, "('rgb', 'depth')")
        for m in modalities:
            checks.choice("modality", m, IMAGE_MODALITIES)
        checks.choice("camera", camera, C.CAMERAS)
        width, height = checks.size("render size (width, height)", (width, height), MAX_RENDER_SIZE)
        out: dict[str, Any] = {}
        if "rgb" in modalities or "depth" in modalities:
            rgb, depth = self.renderer.render(self.data, camera, width, height, depth="depth" in modalities)
            if "rgb" in modalities:
                out["rgb"] = rgb
            if depth is not None:
                out["depth"] = depth
        if "segmentation" in modalities:
            out["segmentation"] = self.renderer.segmentation(self.data, camera, width, height)
        return out

    def render(self) -> npt.NDArray[np.uint8] | None:
        """The render camera's RGB frame (``render_mode="rgb_array"``), else None."""
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode='rgb_array'; nothing rendered")
            return None
        w, h = self.config.render_size
        return self.renderer.render(self.data, self.config.render_camera, w, h)[0]

    def __getstate__(self) -> dict[str, Any]:
        """Everything but the renderer, whose GL context cannot be copied; a copy makes its own on first use."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    def close(self) -> None:
        """Free the renderer's GL resources."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()


def make_fetch_tidy(render_mode: str | None = None, **kwargs: Any) -> FetchTidyEnv:
    """The registered entry point of FetchTidy-v0: :class:`FetchTidyEnv` with these settings.

    A function rather than the class, so that ``gymnasium.make(..., render_mode="human")``
    reaches the env's own message instead of Gymnasium wrapping it in a window it cannot open.
    """
    return FetchTidyEnv(render_mode=render_mode, **kwargs)
