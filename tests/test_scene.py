"""The compiled scene: the Fetch edited as specified, cameras, slots, compile once."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from fetch_tidy import constants as C
from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.scene import spec_parts


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    e = FetchTidyEnv(object_set="proxy", max_objects=6, cache_dir=tmp_path_factory.mktemp("c"))
    yield e
    e.close()


def test_fetch_is_edited_for_joint_control(env):
    m = env.model
    # No mocap weld; the only equalities are the per-slot attach welds, off unless grasp="attach".
    assert m.nmocap == 0 and m.neq == env.config.max_objects
    assert not m.eq_active0.any() and not env.data.eq_active.any()
    base = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, C.BASE_BODY)
    assert m.body_jntnum[base] == 0 and np.allclose(m.body_pos[base], 0)
    names = [m.actuator(i).name for i in range(m.nu)]
    assert names == list(C.ACTUATED_JOINTS)
    for i in range(m.nu):
        assert m.actuator_gaintype[i] == mujoco.mjtGain.mjGAIN_FIXED and m.actuator_gainprm[i, 0] > 0
        assert m.actuator_biasprm[i, 2] < 0  # velocity damping present
    for name in C.ARM_BODIES:
        assert m.body_gravcomp[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)] == 1.0
    assert m.nq == 12 + 7 * env.config.max_objects


def test_cameras(env):
    assert set(env.scene.camera_ids) == set(C.CAMERAS)


def test_model_is_compiled_once(env, monkeypatch):
    calls = []
    original = mujoco.MjSpec.compile

    def counting(self, *args, **kwargs):
        calls.append(1)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(mujoco.MjSpec, "compile", counting)
    mujoco.MjSpec().compile()  # the counter works
    assert calls == [1]
    model = env.model
    for seed in range(3):
        env.reset(seed=seed, options={"n_objects": 4 + seed})
        env.step(env.action_space.sample())
    assert env.model is model and calls == [1]


def test_reset_restores_the_full_state(env):
    env.reset(seed=9)
    q1, v1, c1 = env.data.qpos.copy(), env.data.qvel.copy(), env.data.ctrl.copy()
    for _ in range(10):
        env.step(env.action_space.sample())
    env.reset(seed=9)
    np.testing.assert_array_equal(env.data.qpos, q1)
    np.testing.assert_array_equal(env.data.qvel, v1)
    np.testing.assert_array_equal(env.data.ctrl, c1)
    assert env.data.time == 0.0


def test_unused_slots_are_hidden_and_do_not_collide(env):
    env.reset(seed=0, options={"n_objects": 4})
    m = env.model
    for slot in range(4, env.config.max_objects):
        geoms = np.flatnonzero(m.geom_bodyid == env.scene.slot_bodies[slot])
        assert np.all(m.geom_contype[geoms] == 0) and np.all(m.geom_group[geoms] == spec_parts.GROUP_HIDDEN)
