"""The start of an episode: which objects, dropped where, settled until still, and whether the
simulation stayed stable."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from fetch_tidy import checks
from fetch_tidy.envs.config import FetchTidyConfig
from fetch_tidy.errors import ConfigError, SceneError
from fetch_tidy.geometry import quat_tilt, yaw_quat
from fetch_tidy.scene.builder import Scene
from fetch_tidy.scene.messy import sample_classes, sample_drop_poses

UNSTABLE = (
    (mujoco.mjtWarning.mjWARN_BADQACC, "bad qacc (simulation unstable)"),
    (mujoco.mjtWarning.mjWARN_BADQVEL, "bad qvel (simulation unstable)"),
    (mujoco.mjtWarning.mjWARN_BADQPOS, "bad qpos (simulation unstable)"),
)
UNSTABLE_IDS = np.array([int(w) for w, _ in UNSTABLE])
UPRIGHT_TILT = 0.2  # radians; more than this counts as toppled


def draw_names(
    cfg: FetchTidyConfig, classes: Sequence[str], rng: np.random.Generator, options: dict[str, Any]
) -> list[str]:
    """The classes of an episode's objects: ``options['objects']`` as given, else a draw of
    ``options['n_objects']`` (default: a count in the configured range)."""
    if "objects" in options:
        names = [str(n) for n in checks.sequence("options['objects']", options["objects"], "['004_sugar_box']")]
        unknown = [n for n in names if n not in classes]
        if unknown or not 1 <= len(names) <= cfg.max_objects:
            raise SceneError(f"options['objects']={names}: need 1 to {cfg.max_objects} names from {', '.join(classes)}")
        if options.get("n_objects") is not None and options["n_objects"] != len(names):
            raise ConfigError(
                f"options['n_objects']={options['n_objects']!r} with {len(names)} options['objects']: "
                "the objects set the count; give one of the two"
            )
        return names
    n = options.get("n_objects")
    if n is None:
        n = int(rng.integers(cfg.min_objects, cfg.max_objects + 1))
    else:
        n = checks.integer("options['n_objects']", n, cfg.min_objects, cfg.max_objects)
    return sample_classes(rng, cfg.objects, int(n), cfg.table, cfg.tidy_style)


def drop_objects(
    cfg: FetchTidyConfig,
    sc: Scene,
    d: mujoco.MjData,
    rng: np.random.Generator,
    names: list[str],
    home: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
) -> bool:
    """Drop ``names`` at random spots, the robot at ``home`` (qpos, ctrl), and settle; False if one
    toppled (unless allowed) or left the table, or the simulation went unstable."""
    m = sc.model
    poses = sample_drop_poses(rng, names, cfg.table)
    mujoco.mj_resetData(m, d)  # also turns every attach weld off
    d.qpos[:], d.ctrl[:] = home
    for slot in range(sc.max_objects):
        sc.assign(slot, names[slot] if slot < len(names) else None)
    for slot, (x, y, yaw) in enumerate(poses):
        a = sc.slot_qpos[slot]
        if cfg.allow_toppled:
            q = rng.normal(size=4)
            q /= np.linalg.norm(q)
            z = cfg.table.height + 0.15  # high enough for any orientation to clear the top
        else:
            q, z = yaw_quat(yaw), cfg.table.height + 0.003
        d.qpos[a : a + 3] = (x, y, z)
        d.qpos[a + 3 : a + 7] = q
    mujoco.mj_forward(m, d)
    settle(cfg, sc, d, len(names))
    d.time = 0.0
    t = cfg.table
    for slot in range(len(names)):
        a = sc.slot_qpos[slot]
        com = d.xipos[sc.slot_bodies[slot]]
        if not (t.height < com[2] < t.height + 0.25 and t.covers(com[0], com[1])):
            return False
        if not cfg.allow_toppled and quat_tilt(d.qpos[a + 3 : a + 7]) > UPRIGHT_TILT:
            return False
    return not unstable(d)


def settle(cfg: FetchTidyConfig, sc: Scene, d: mujoco.MjData, n: int) -> None:
    """Step until the first ``n`` objects move slower than ``settle_speed`` (or ``settle_max_steps``)."""
    m = sc.model
    dofs = np.concatenate([np.arange(s, s + 6) for s in sc.slot_dof[:n]])
    steps = 0
    while steps < cfg.settle_max_steps:
        mujoco.mj_step(m, d, nstep=10)
        steps += 10
        if np.abs(d.qvel[dofs]).max() < cfg.settle_speed and steps >= 20:
            break


def unstable(d: mujoco.MjData) -> str | None:
    """Why the simulation went unstable since the last call (its warning counters, reset here), or None."""
    counts = d.warning.number[UNSTABLE_IDS]  # one read of the three counters
    if not counts.any():
        return None
    for w, _ in UNSTABLE:
        d.warning[w].number = 0
    return UNSTABLE[int(np.flatnonzero(counts)[0])][1]
