"""Headless rendering: cameras, sizes, depth, segmentation ids, MP4 output, RecordVideo."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

from fetch_tidy import constants as C
from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.errors import ConfigError
from fetch_tidy.rendering import camera_extrinsics, camera_intrinsics
from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT, SEG_ROBOT, SEG_TABLE
from fetch_tidy.video import read_mp4_frames


@pytest.fixture
def env(cache_dir):
    e = FetchTidyEnv(object_set="proxy", render_mode="rgb_array", cache_dir=cache_dir)
    e.reset(seed=3)
    yield e
    e.close()


@pytest.mark.parametrize("camera", C.CAMERAS)
def test_every_camera_renders_the_table(env, camera):
    images = env.render_images(camera, 96, 72, ("rgb", "depth", "segmentation"))
    assert images["rgb"].shape == (72, 96, 3) and images["rgb"].dtype == np.uint8
    assert images["depth"].shape == (72, 96) and np.isfinite(images["depth"]).all()
    cls, inst = images["segmentation"]
    if camera != C.GRIPPER_CAMERA:
        assert (cls == SEG_TABLE).any(), camera


def test_segmentation_ids_match_the_objects(env):
    cls, inst = env.render_images("front", 320, 240, ("segmentation",))["segmentation"]
    assert (cls == SEG_ROBOT).any() and (cls == SEG_TABLE).any()
    for slot, name in enumerate(env.object_names):
        mask = inst == SEG_FIRST_OBJECT + slot
        if mask.any():
            assert np.all(cls[mask] == SEG_FIRST_OBJECT + OBJECT_NAMES.index(name))
    seen = {int(i) - SEG_FIRST_OBJECT for i in np.unique(inst) if i >= SEG_FIRST_OBJECT}
    assert seen <= set(range(len(env.object_names))) and len(seen) >= len(env.object_names) - 2


def test_projected_object_centres_land_in_their_masks(env):
    w, h = 320, 240
    cam = env.scene.camera_ids["front"]
    K = camera_intrinsics(env.model, cam, w, h)
    T = camera_extrinsics(env.data, cam)
    _, inst = env.render_images("front", w, h, ("segmentation",))["segmentation"]
    hits = 0
    for slot in range(len(env.object_names)):
        centre = env.data.xipos[env.scene.slot_bodies[slot]]
        p = T[:3, :3] @ centre + T[:3, 3]
        u, v = (K @ (p / p[2]))[:2]
        if 0 <= u < w and 0 <= v < h and inst[int(round(v)), int(round(u))] == SEG_FIRST_OBJECT + slot:
            hits += 1
    assert hits >= len(env.object_names) - 1  # one may hide behind another


def test_depth_matches_camera_geometry(env):
    # Pixels of the table top: depth equals the optical-axis distance to the plane z = table height.
    w, h = 160, 120
    cam = env.scene.camera_ids["front"]
    images = env.render_images("front", w, h, ("depth", "segmentation"))
    cls = images["segmentation"][0]
    T = camera_extrinsics(env.data, cam)
    K = camera_intrinsics(env.model, cam, w, h)
    v, u = np.mgrid[0:h, 0:w]
    rays = np.linalg.inv(K) @ np.stack([u.ravel(), v.ravel(), np.ones(u.size)])
    dirs = T[:3, :3].T @ rays
    origin = env.data.cam_xpos[cam]
    t = (env.config.table.height - origin[2]) / dirs[2]
    hit = origin[:, None] + t * dirs
    (x0, x1), (y0, y1) = env.config.table.x_range, env.config.table.y_range
    on_top = (hit[0] > x0) & (hit[0] < x1) & (hit[1] > y0) & (hit[1] < y1) & (cls.ravel() == SEG_TABLE)
    assert on_top.sum() > 1000
    err = np.abs(images["depth"].ravel()[on_top] - t[on_top])
    assert np.median(err) < 0.005


def test_render_sizes_and_limits(env):
    assert env.render().shape == (480, 640, 3)
    with pytest.raises(ConfigError, match="render size"):
        env.render_images("front", 5000, 10)


def test_close_frees_the_renderer(env):
    env.render()
    r = env._renderer
    env.close()
    assert env._renderer is None
    with pytest.raises(RuntimeError, match="closed"):
        r.render(env.data, "front", 8, 8)


def test_cli_render_writes_a_decodable_mp4(tmp_path):
    out = tmp_path / "ep.mp4"
    res = subprocess.run(
        [sys.executable, "-m", "fetch_tidy.cli", "render", "--object-set", "proxy", "--steps", "7", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    assert str(out) in res.stdout
    assert read_mp4_frames(out) == 8


def test_cli_reports_errors_cleanly(tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "fetch_tidy.cli", "render", "--object-set", "ycb", "--ycb-dir", str(tmp_path / "x")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 2
    assert "does not exist" in res.stderr and "Traceback" not in res.stderr


def test_record_video_wrapper(tmp_path, cache_dir):
    from gymnasium.wrappers import RecordVideo

    e = RecordVideo(
        gym.make(
            "FetchTidy-v0", render_mode="rgb_array", object_set="proxy", cache_dir=cache_dir, render_size=(160, 128)
        ),
        str(tmp_path),
        episode_trigger=lambda i: True,
        disable_logger=True,
    )
    e.reset(seed=0)
    for _ in range(5):
        e.step(e.action_space.sample())
    e.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert len(videos) == 1 and read_mp4_frames(videos[0]) == 6


def test_renders_headless_when_mujoco_was_imported_first():
    code = (
        "import os; os.environ.pop('MUJOCO_GL', None); import mujoco; from fetch_tidy.envs import FetchTidyEnv; "
        "e = FetchTidyEnv(object_set='proxy'); e.reset(seed=0); "
        "print(e.render_images('front', 32, 24)['rgb'].std() > 0)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "True"


def test_an_interrupted_video_leaves_no_file(tmp_path):
    from fetch_tidy.video import write_mp4

    def frames():
        for _ in range(5):
            yield np.zeros((32, 48, 3), np.uint8)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_mp4(frames(), tmp_path / "e.mp4", fps=10)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ConfigError, match="ending in .mp4"):
        write_mp4(iter(()), tmp_path / "e.avi", fps=10)
