"""FetchTidy-v0 as a Gymnasium env: API contract, determinism, rewards, bad input."""

from __future__ import annotations

import hashlib
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import fetch_tidy  # noqa: F401
from fetch_tidy.constants import GRIPPER_BODY
from fetch_tidy.envs import DmEnvAdapter, FetchTidyEnv
from fetch_tidy.errors import ConfigError, InvalidActionError, SceneError, UnknownNameError


@pytest.fixture
def env(cache_dir):
    e = FetchTidyEnv(object_set="proxy", cache_dir=cache_dir)
    yield e
    e.close()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"control": "joint"},
        {"control": "ee"},
        {"control": "joint", "image_obs": ("rgb", "depth", "segmentation"), "obs_size": (64, 48)},
    ],
    ids=["joint", "ee", "images"],
)
def test_check_env_passes(kwargs, cache_dir):
    e = gym.make("FetchTidy-v0", object_set="proxy", cache_dir=cache_dir, **kwargs).unwrapped
    try:
        check_env(e, skip_render_check=True)
    finally:
        e.close()


def test_make_by_module_path_without_import():
    code = (
        "import gymnasium as gym; e = gym.make('fetch_tidy:FetchTidy-v0', object_set='proxy'); "
        "e.reset(seed=0); print('ok')"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("ok")


_ROLLOUT = """
import hashlib, numpy as np, gymnasium as gym, fetch_tidy
e = gym.make('FetchTidy-v0', object_set='proxy')
obs, _ = e.reset(seed=123)
h = hashlib.sha256(obs['observation'].tobytes())
e.action_space.seed(5)
for _ in range(20):
    obs, *_ = e.step(e.action_space.sample())
    h.update(obs['observation'].tobytes())
print(h.hexdigest())
"""


def test_same_seed_same_observations_in_two_processes():
    digests = []
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", _ROLLOUT], capture_output=True, text=True, timeout=180)
        assert out.returncode == 0, out.stderr
        digests.append(out.stdout.strip().splitlines()[-1])
    assert digests[0] == digests[1]


def test_two_seeds_give_different_scenes(env):
    a, _ = env.reset(seed=1)
    b, _ = env.reset(seed=2)
    assert not np.allclose(a["achieved_goal"], b["achieved_goal"])


def test_random_steps_stay_finite(env):
    obs, _ = env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(200):
        obs, reward, _, truncated, info = env.step(env.action_space.sample())
        assert all(np.isfinite(v).all() for v in obs.values())
        assert np.isfinite(reward)
        assert not truncated, info.get("unstable")


def test_observation_layout_and_padding(env):
    obs, info = env.reset(seed=4, options={"n_objects": 5})
    n_slots = env.config.max_objects
    assert info["n_objects"] == 5
    objs = obs["observation"][21:].reshape(n_slots, 8)
    assert objs[:5, 7].tolist() == [1.0] * 5 and not objs[5:].any()
    np.testing.assert_allclose(objs[:5, :3].ravel(), obs["achieved_goal"][:15])
    assert not obs["achieved_goal"][15:].any() and not obs["desired_goal"][15:].any()
    np.testing.assert_allclose(obs["observation"][18:21], env.data.site_xpos[env.scene.grip_site])


def test_compute_reward_is_vectorised_and_matches_step(env):
    obs, _ = env.reset(seed=0)
    obs, reward, _, _, info = env.step(env.action_space.sample())
    assert env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) == reward
    batch_a = np.stack([obs["achieved_goal"], obs["desired_goal"]])
    batch_d = np.stack([obs["desired_goal"], obs["desired_goal"]])
    r = env.compute_reward(batch_a, batch_d, [info, info])
    assert r.shape == (2,) and r[1] == 0.0 and r[0] == -1.0
    assert info["is_success"] is False and len(info["placed"]) == env.config.max_objects


def test_success_when_objects_sit_on_their_goals(env):
    env.reset(seed=0)
    for slot, (x, y, yaw) in enumerate(env.goal_poses):
        a = env.scene.slot_qpos[slot]
        env.data.qpos[a : a + 3] = (x, y, env.config.table.height + 0.002)
        env.data.qpos[a + 3 : a + 7] = (np.cos(yaw / 2), 0, 0, np.sin(yaw / 2))
        env.data.qvel[env.scene.slot_dof[slot] : env.scene.slot_dof[slot] + 6] = 0
    obs, reward, _, _, info = env.step(np.append(env.data.qpos[env.scene.qpos_planning], 1.0))
    assert info["is_success"], info["distances"]
    assert reward == 0.0


def test_dense_reward_is_minus_summed_distance(cache_dir):
    e = FetchTidyEnv(object_set="proxy", reward_type="dense", cache_dir=cache_dir)
    obs, _ = e.reset(seed=0)
    obs, reward, _, _, info = e.step(e.action_space.sample())
    assert reward == pytest.approx(-info["distances"].sum())
    e.close()


def test_nan_action_raises_and_out_of_range_is_clipped(env):
    env.reset(seed=0)
    bad = np.zeros(env.action_space.shape)
    bad[0] = np.nan
    with pytest.raises(InvalidActionError, match="NaN"):
        env.step(bad)
    with pytest.raises(InvalidActionError, match="shape"):
        env.step(np.zeros(3))
    big = np.full(env.action_space.shape, 1e6)
    before = env.data.ctrl[env.scene.act_planning].copy()
    env.step(big)
    moved = env.data.ctrl[env.scene.act_planning] - before
    assert np.all(moved >= -1e-12) and np.all(moved <= env._max_slew + 1e-12)  # slewing toward the clipped target
    for _ in range(120):
        env.step(big)
    np.testing.assert_allclose(env.data.ctrl[env.scene.act_planning], env.action_space.high[:8], rtol=1e-6)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"objects": ("999_banana",)}, UnknownNameError, "known objects"),
        ({"min_objects": 0}, ConfigError, "min_objects"),
        ({"min_objects": 6, "max_objects": 4}, ConfigError, "min_objects"),
        ({"max_objects": 11}, ConfigError, "<= 10"),
        ({"obs_camera": "ceiling"}, ConfigError, "allowed"),
        ({"control": "torque"}, ConfigError, "joint, ee"),
        ({"object_set": "lego"}, ConfigError, "auto, ycb, proxy"),
        ({"colour": "red"}, ConfigError, "unknown FetchTidy setting"),
        ({"objects": ("035_power_drill",), "min_objects": 10, "max_objects": 10}, SceneError, "impossible"),
    ],
)
def test_bad_configuration_gets_a_clear_error(kwargs, error, match, cache_dir):
    with pytest.raises(error, match=match):
        FetchTidyEnv(object_set=kwargs.pop("object_set", "proxy"), cache_dir=cache_dir, **kwargs)


def test_bad_reset_options(env):
    with pytest.raises(ConfigError, match=r"options\['n_objects'\]=9; allowed: a whole number >= \d+ and <= \d+"):
        env.reset(seed=0, options={"n_objects": 9})
    with pytest.raises(SceneError, match="names from"):
        env.reset(seed=0, options={"objects": ["999_banana"]})


def test_unknown_camera_render(env):
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="camera='ceiling'; allowed: .*head"):
        env.render_images("ceiling", 32, 32)


def test_unstable_physics_truncates_with_reason(env):
    env.reset(seed=0)
    env.data.qvel[env.scene.slot_dof[0]] = 1e12
    _, _, terminated, truncated, info = env.step(env.action_space.sample())
    assert truncated and not terminated
    assert "unstable" in info["unstable"]


def test_vector_env_async(cache_dir):
    envs = gym.make_vec(
        "FetchTidy-v0", num_envs=2, vectorization_mode="async", object_set="proxy", cache_dir=str(cache_dir)
    )
    try:
        obs, info = envs.reset(seed=[0, 1])
        assert obs["observation"].shape[0] == 2
        obs, reward, term, trunc, info = envs.step(envs.action_space.sample())
        assert reward.shape == (2,)
        assert not np.allclose(obs["achieved_goal"][0], obs["achieved_goal"][1])
    finally:
        envs.close()


def test_dm_env_adapter(cache_dir):
    import dm_env

    d = DmEnvAdapter(gym.make("FetchTidy-v0", object_set="proxy", cache_dir=cache_dir, max_episode_steps=3), seed=0)
    ts = d.reset()
    assert ts.first() and set(ts.observation) == set(d.observation_spec())
    spec = d.action_spec()
    for _ in range(3):
        ts = d.step(np.clip(np.zeros(spec.shape), spec.minimum, spec.maximum).astype(spec.dtype))
    assert ts.last() and ts.discount == 1.0  # time limit: truncation
    assert isinstance(ts, dm_env.TimeStep)
    d.close()


def test_sb3_env_checker_and_her_buffer(cache_dir):
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    e = gym.make("FetchTidy-v0", object_set="proxy", cache_dir=cache_dir, control="ee", max_episode_steps=10)
    sb3_check_env(e.unwrapped, warn=False)
    model = sb3.SAC(
        "MultiInputPolicy",
        e,
        replay_buffer_class=sb3.HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 2, "goal_selection_strategy": "future"},
        learning_starts=20,
        batch_size=16,
        policy_kwargs={"net_arch": [32]},
        seed=0,
        device="cpu",
    )
    model.learn(40)
    assert model.replay_buffer.size() > 0
    e.close()


def test_observations_digest_changes_with_actions(env):
    obs0, _ = env.reset(seed=0)
    h0 = hashlib.sha256(obs0["observation"].tobytes()).hexdigest()
    obs1, *_ = env.step(env.action_space.sample())
    assert hashlib.sha256(obs1["observation"].tobytes()).hexdigest() != h0


def test_joint_targets_are_tracked(env):
    """From a pose above the table, a 0.2 rad step on every arm joint (5 cm torso) settles within 1 s."""
    from fetch_tidy.motion.ik import ArmIK

    env.reset(seed=0, options={"n_objects": 4})
    start = ArmIK().solve([0.6, 0.0, 0.8], seed=[0.2, 0, 0.6, 0, 1.5, 0, 1.0, 0])
    assert start.converged
    for _ in range(100):
        env.step(np.append(start.q, 1.0))
    np.testing.assert_allclose(env.data.qpos[env.scene.qpos_planning], start.q, atol=1e-3)
    target = start.q + np.array([0.05] + [0.2] * 7)
    for _ in range(25):  # 1 s at 25 Hz
        env.step(np.append(target, 1.0))
    np.testing.assert_allclose(env.data.qpos[env.scene.qpos_planning], target, atol=2e-3)


def test_arm_start_poses(cache_dir):
    ee = FetchTidyEnv(object_set="proxy", control="ee", cache_dir=cache_dir)
    obs, _ = ee.reset(seed=0)
    grip = obs["observation"][18:21]
    assert grip[2] == pytest.approx(ee.config.table.height + 0.30, abs=0.01)  # auto: ready in ee mode
    joint = FetchTidyEnv(object_set="proxy", control="joint", cache_dir=cache_dir)
    obs_j, _ = joint.reset(seed=0)
    assert obs_j["observation"][18:21][0] < 0.3  # auto: tucked in joint mode, the gripper by the body
    with pytest.raises(ConfigError, match="tucked"):
        FetchTidyEnv(object_set="proxy", arm_start="up", cache_dir=cache_dir)
    ee.close()
    joint.close()


def test_allow_toppled_drops_in_any_orientation_but_keeps_objects_on_the_table(cache_dir):
    from fetch_tidy.geometry import quat_tilt

    e = FetchTidyEnv(object_set="proxy", allow_toppled=True, cache_dir=cache_dir)
    tilts = []
    for seed in range(5):
        e.reset(seed=seed)
        t = e.config.table
        for slot in range(len(e.object_names)):
            com = e.data.xipos[e.scene.slot_bodies[slot]]
            assert com[2] > t.height and abs(com[0] - t.center[0]) < t.half_size[0]
            a = e.scene.slot_qpos[slot]
            tilts.append(quat_tilt(e.data.qpos[a + 3 : a + 7]))
    assert max(tilts) > 1.0  # some objects lie on their side
    e.close()


def test_objects_at_rest_sleep_and_a_new_pose_wakes_them(env):
    """Objects standing still sleep (MuJoCo skips them) while the arm stays awake; setting their
    poses (``arrange``) wakes them, and they stand where they were put."""
    env.reset(seed=0)
    core = env.unwrapped
    m, d = core.model, core.data
    trees = m.body_treeid[core.scene.slot_bodies[: len(core.object_names)]]
    hold = np.zeros(env.action_space.shape)
    hold[:8] = d.qpos[core.scene.qpos_planning]
    for _ in range(8):  # the objects come to rest within a few steps of the reset's settling
        env.step(hold)
    assert (d.tree_asleep[trees] >= 0).all(), d.tree_asleep
    assert d.tree_asleep[m.body_treeid[m.body(GRIPPER_BODY).id]] < 0  # the arm's tree is awake
    goals = np.asarray(core.goal_poses)
    core.arrange(goals)
    assert (d.tree_asleep[trees] < 0).all()
    assert np.abs(core.object_poses()[:, :2] - goals[:, :2]).max() < 0.005
