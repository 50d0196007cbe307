"""What FetchTidy-v0 is made of before it runs: its observation and action spaces, the render modes it
takes, and the ready pose of the arm above the table."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from fetch_tidy.envs.config import FetchTidyConfig
from fetch_tidy.errors import ConfigError, SceneError
from fetch_tidy.motion.ik import READY_SEED, ArmIK
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES, SEG_FIRST_OBJECT
from fetch_tidy.scene.table import Table

#: Length of the robot part of ``observation``; object slots follow, 8 values each.
OBS_ROBOT_DIM = 21
#: Where the grip-site position sits in ``observation``.
OBS_GRIP_POS = slice(18, 21)


def check_render_mode(render_mode: str | None) -> None:
    """Refuse a render mode the env does not have, saying what to do instead."""
    if render_mode == "human":
        raise ConfigError(
            "render_mode='human': FetchTidy-v0 renders headless and opens no window; use "
            "render_mode='rgb_array' and show the frames of env.render() yourself (or wrap that env in "
            "gymnasium.wrappers.HumanRendering on a machine with a display)"
        )
    if render_mode not in (None, "rgb_array"):
        raise ConfigError(f"render_mode={render_mode!r}; allowed: None, 'rgb_array'")


def ready_pose(ik: ArmIK, table: Table) -> npt.NDArray[np.float64]:
    """Torso and arm joints of the ready pose: the grip site 30 cm above the table's near edge."""
    ready = ik.solve([table.x_range[0] + 0.12, table.center[1], table.height + 0.30], seed=READY_SEED)
    if not ready.converged:
        raise SceneError(f"no IK solution for the ready pose above this table ({ready.position_error:.3f} m off)")
    return ready.q


def observation_space(cfg: FetchTidyConfig) -> spaces.Dict:
    """The robot and object-slot vector, the goals, and the camera images ``cfg`` asks for."""
    n = cfg.max_objects
    obs_dim = OBS_ROBOT_DIM + 8 * n
    obs_spaces: dict[str, spaces.Space[Any]] = {
        "observation": spaces.Box(-np.inf, np.inf, (obs_dim,), np.float64),
        "achieved_goal": spaces.Box(-np.inf, np.inf, (3 * n,), np.float64),
        "desired_goal": spaces.Box(-np.inf, np.inf, (3 * n,), np.float64),
    }
    w, h = cfg.obs_size
    if "rgb" in cfg.image_obs:
        obs_spaces["rgb"] = spaces.Box(0, 255, (h, w, 3), np.uint8)
    if "depth" in cfg.image_obs:
        obs_spaces["depth"] = spaces.Box(0.0, np.inf, (h, w, 1), np.float32)
    if "segmentation" in cfg.image_obs:
        obs_spaces["segmentation"] = spaces.Box(0, max(NUM_SEG_CLASSES, SEG_FIRST_OBJECT + n), (h, w, 2), np.int32)
    return spaces.Dict(obs_spaces)


def action_space(
    cfg: FetchTidyConfig, ctrl_lo: npt.NDArray[np.float64], ctrl_hi: npt.NDArray[np.float64]
) -> spaces.Box:
    """``joint``: the planning joints' targets within their control ranges and the gripper in
    [-1, 1]; ``ee``: a grip-site displacement and the gripper, each in [-1, 1]."""
    if cfg.control == "joint":
        lo = np.append(ctrl_lo, -1.0)
        hi = np.append(ctrl_hi, 1.0)
        return spaces.Box(lo.astype(np.float32), hi.astype(np.float32), dtype=np.float32)
    return spaces.Box(-1.0, 1.0, (4,), np.float32)
