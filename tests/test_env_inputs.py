"""Bad input to the env gets a clear error naming the setting and what is allowed; copies and forks work."""

from __future__ import annotations

import copy
import math
import pickle

import gymnasium as gym
import numpy as np
import pytest

import fetch_tidy  # noqa: F401  (registers the envs)
from fetch_tidy.envs import FetchTidyConfig, FetchTidyEnv
from fetch_tidy.errors import ConfigError, UnknownSettingError

SMALL = {"object_set": "proxy", "min_objects": 2, "max_objects": 3}

# (setting, bad value, words the message must hold)
BAD_SETTINGS = [
    ("distance_threshold", math.nan, "distance_threshold=nan"),
    ("distance_threshold", math.inf, "finite"),
    ("distance_threshold", -0.01, "> 0"),
    ("ee_step", math.nan, "ee_step=nan"),
    ("ee_step", math.inf, "ee_step=inf"),
    ("ee_step", 0.0, "> 0"),
    ("settle_max_steps", -5, "settle_max_steps=-5"),
    ("settle_speed", -1.0, "settle_speed=-1.0"),
    ("settle_speed", math.nan, "settle_speed=nan"),
    ("n_substeps", 2.5, "n_substeps=2.5; must be a whole number"),
    ("n_substeps", 0, ">= 1"),
    ("max_objects", "8", "max_objects='8'; must be a whole number"),
    ("min_objects", True, "whole number"),
    ("max_objects", 11, "<= 10"),
    ("objects", "003_cracker_box", "must be a list or tuple"),
    ("image_obs", "rgb", "must be a list or tuple"),
    ("image_obs", ("ir",), "allowed: rgb, depth, segmentation"),
    ("obs_size", (128,), "(width, height)"),
    ("obs_size", (128.5, 96), "obs_size width=128.5"),
    ("render_size", (4000, 480), "<= 1920"),
    ("render_camera", "nowhere", "allowed: head"),
    ("allow_toppled", "yes", "True or False"),
    ("texture_size", 0, ">= 1"),
    ("ycb_dir", 3, "folder path"),
    ("control", "torque", "allowed: joint, ee"),
]


@pytest.mark.parametrize(("name", "value", "words"), BAD_SETTINGS, ids=[f"{n}={v!r}" for n, v, _ in BAD_SETTINGS])
def test_bad_settings_are_refused_naming_the_setting(name, value, words):
    with pytest.raises(ConfigError) as err:
        FetchTidyConfig(**{name: value})
    assert words in str(err.value)


def test_numpy_numbers_are_accepted_as_their_python_types():
    cfg = FetchTidyConfig(max_objects=np.int64(6), ee_step=np.float32(0.04), objects=["004_sugar_box"])
    assert type(cfg.max_objects) is int and type(cfg.ee_step) is float and cfg.objects == ("004_sugar_box",)


def test_unknown_keyword_is_a_type_error_in_pythons_words():
    with pytest.raises(TypeError, match="unexpected keyword argument 'frameskip'") as err:
        gym.make("FetchTidy-v0", frameskip=1, **SMALL)
    assert isinstance(err.value, UnknownSettingError) and "settings: " in str(err.value)


def test_torchrl_gym_env_builds_and_steps():
    torchrl = pytest.importorskip("torchrl.envs")  # probes keywords, expecting Python's TypeError
    env = torchrl.GymEnv("FetchTidy-v0", **SMALL)
    td = env.rand_step(env.reset())
    assert ("next", "reward") in td.keys(include_nested=True)
    env.close()


def test_render_mode_human_gets_the_envs_own_message():
    with pytest.raises(ConfigError, match="render_mode='human'.*rgb_array"):
        gym.make("FetchTidy-v0", render_mode="human", **SMALL)


@pytest.fixture(scope="module")
def env():
    e = FetchTidyEnv(**SMALL)
    yield e
    e.close()


def test_reset_options_are_checked(env):
    with pytest.raises(ConfigError, match=r"reset options \['n_object'\] are unknown; allowed: objects, n_objects"):
        env.reset(seed=0, options={"n_object": 2})
    with pytest.raises(ConfigError, match="must be a list or tuple"):
        env.reset(seed=0, options={"objects": "004_sugar_box"})
    with pytest.raises(ConfigError, match=r"options\['n_objects'\]=2.5"):
        env.reset(seed=0, options={"n_objects": 2.5})
    env.reset(seed=0, options={"n_objects": np.int64(2)})
    assert len(env.object_names) == 2


def test_render_images_refuses_unknown_modalities_and_cameras(env):
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="modality='ir'; allowed: rgb, depth, segmentation"):
        env.render_images("head", 32, 24, ("ir",))
    with pytest.raises(ConfigError, match="must be a list or tuple"):
        env.render_images("head", 32, 24, "rgb")
    with pytest.raises(ConfigError, match="camera='nowhere'"):
        env.render_images("nowhere", 32, 24)


def test_copy_and_pickle_after_rendering(env):
    env.reset(seed=1)
    first = env.render_images("head", 32, 24)["rgb"]
    for twin in (copy.deepcopy(env), pickle.loads(pickle.dumps(env))):
        assert np.array_equal(twin.render_images("head", 32, 24)["rgb"], first)
        assert twin.object_names == env.object_names
        twin.close()
    assert np.array_equal(env.render_images("head", 32, 24)["rgb"], first)


def test_async_vector_env_with_images_after_the_parent_rendered(env):
    env.reset(seed=2)
    before = env.render_images("head", 32, 24)["rgb"]  # the parent has rendered; make_vec then forks
    venv = gym.make_vec("FetchTidy-v0", num_envs=2, vectorization_mode="async", image_obs=("rgb",), **SMALL)
    try:
        obs, _ = venv.reset(seed=0)
        assert obs["rgb"].shape == (2, 96, 128, 3) and obs["rgb"].any()
        obs, *_ = venv.step(venv.action_space.sample())
        assert obs["rgb"].shape == (2, 96, 128, 3)
    finally:
        venv.close()
    assert np.array_equal(env.render_images("head", 32, 24)["rgb"], before)
