"""Long checks over many episodes: every messy scene settles upright on the table and physics stays stable."""

from __future__ import annotations

import numpy as np
import pytest

from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.geometry import quat_tilt
from fetch_tidy.scene.catalog import object_info

SEEDS = list(range(40))


def _seed_params(seeds):
    return [
        pytest.param(s, marks=[pytest.mark.slow, pytest.mark.ci_subset] if s < 4 else pytest.mark.slow) for s in seeds
    ]


def _check_scene(env: FetchTidyEnv) -> None:
    t = env.config.table
    n = len(env.object_names)
    pos = np.array([env.data.qpos[env.scene.slot_qpos[i] : env.scene.slot_qpos[i] + 7] for i in range(n)])
    for i, name in enumerate(env.object_names):
        assert abs(pos[i, 2] - t.height) < 0.01, (name, pos[i, 2])
        assert quat_tilt(pos[i, 3:]) < 0.2, name
        assert t.reachable(pos[i, 0], pos[i, 1]) or np.hypot(*(pos[i, :2] - t.reach_center)) < t.reach[1] + 0.03
    contacts = env.data.contact[: env.data.ncon]
    bodies = set(env.scene.slot_bodies[:n].tolist())
    for c in contacts:
        b1, b2 = env.model.geom_bodyid[c.geom1], env.model.geom_bodyid[c.geom2]
        if b1 in bodies and b2 in bodies:
            assert c.dist > -0.005, "objects interpenetrate"
    assert all(object_info(nm) for nm in env.object_names)


@pytest.fixture(scope="module")
def proxy_env(tmp_path_factory):
    e = FetchTidyEnv(object_set="proxy", cache_dir=tmp_path_factory.mktemp("c"))
    yield e
    e.close()


@pytest.fixture(scope="module")
def ycb_env(ycb_dir, tmp_path_factory):
    e = FetchTidyEnv(object_set="ycb", ycb_dir=ycb_dir, cache_dir=tmp_path_factory.mktemp("c"))
    yield e
    e.close()


@pytest.mark.parametrize("seed", _seed_params(SEEDS))
def test_messy_scene_settles_proxy(proxy_env, seed):
    proxy_env.reset(seed=seed)
    _check_scene(proxy_env)


@pytest.mark.parametrize("seed", _seed_params(SEEDS))
def test_messy_scene_settles_ycb(ycb_env, seed):
    ycb_env.reset(seed=seed)
    _check_scene(ycb_env)


@pytest.mark.slow
@pytest.mark.ci_subset
@pytest.mark.parametrize("control", ["joint", "ee"])
def test_long_random_rollout_is_stable(ycb_env, control, tmp_path):
    env = FetchTidyEnv(
        object_set="ycb", ycb_dir=ycb_env.scene.library.folder, control=control, cache_dir=tmp_path, max_objects=8
    )
    env.reset(seed=11)
    env.action_space.seed(11)
    for _ in range(500):
        obs, _, _, truncated, info = env.step(env.action_space.sample())
        assert not truncated, info.get("unstable")
        assert np.isfinite(obs["observation"]).all()
    env.close()
