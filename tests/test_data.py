"""The paired messy/tidy dataset: round trip, tidy twins, masks against poses, resume, splits, bad input."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.data.generate import GenerateConfig, generate, make_pair
from fetch_tidy.data.shards import read_manifest, read_shard, shard_path
from fetch_tidy.data.sheet import contact_sheet
from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.errors import ConfigError
from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT
from fetch_tidy.scene.tidy import tidy_layout

SETTINGS = {"object_set": "proxy", "min_objects": 2, "max_objects": 4, "control": "joint", "arm_start": "tucked"}
CFG = GenerateConfig(pairs=5, views=("top", "head"), size=(48, 36), seed=3, shard_size=2)


def _make(tmp_path, name="ds", cfg=CFG):
    out = tmp_path / name
    generate(out, cfg, functools.partial(FetchTidyEnv, **SETTINGS), SETTINGS, progress=False)
    return out


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return _make(tmp_path_factory.mktemp("data"))


def test_round_trip_gives_the_arrays_that_were_made(dataset):
    env = FetchTidyEnv(**SETTINGS)
    try:
        fresh = make_pair(env, CFG, 3)
    finally:
        env.close()
    stored = PairDataset(dataset, "all").pair(3)
    for key in ("rgb", "semantic", "instance", "depth", "classes", "n_objects", "poses", "extrinsics"):
        np.testing.assert_array_equal(stored[key], fresh[key], err_msg=key)
    m = read_manifest(dataset)
    assert m["complete"] and m["generation"]["pairs"] == 5 and m["env"]["object_set"] == "proxy"
    assert "package_version" in m


def test_every_tidy_scene_holds_its_messy_scene_objects_at_their_tidy_spots(dataset):
    ds = PairDataset(dataset, "all")
    for i in range(5):
        p = ds.pair(i)
        n = int(p["n_objects"])
        assert (p["classes"][:n] >= 0).all() and (p["classes"][n:] == -1).all()
        for s in (0, 1):  # both scenes show exactly the same instances
            seen = set(np.unique(p["instance"][s, 0])) - {0, 1, 2}
            assert seen <= {SEG_FIRST_OBJECT + k for k in range(n)}
        from fetch_tidy.scene.catalog import OBJECT_NAMES

        names = [OBJECT_NAMES[c] for c in p["classes"][:n]]
        goals = tidy_layout(names, FetchTidyEnv(**SETTINGS).config.table)
        np.testing.assert_allclose(p["poses"][1, :n, :2], goals[:, :2], atol=0.01)


def test_masks_agree_with_poses(dataset):
    ds = PairDataset(dataset, "all")
    checked = 0
    for i in range(5):
        p = ds.pair(i)
        K = p["intrinsics"][0]  # the top view
        for s in (0, 1):
            for k in range(int(p["n_objects"])):
                centre = p["poses"][s, k, :3] + [0, 0, 0.01]
                cam = p["extrinsics"][s, 0] @ np.append(centre, 1.0)
                u, v = (K @ cam[:3])[:2] / cam[2]
                h, w = p["instance"].shape[-2:]
                if not (0 <= u < w and 0 <= v < h):
                    continue
                ys, xs = np.nonzero(p["instance"][s, 0] == SEG_FIRST_OBJECT + k)
                assert len(xs), f"pair {i} object {k} projects into the image but has no pixels"
                assert xs.min() - 2 <= u <= xs.max() + 2 and ys.min() - 2 <= v <= ys.max() + 2
                checked += 1
    assert checked >= 10


def test_a_killed_run_resumes_to_the_same_data(dataset, tmp_path):
    resumed = tmp_path / "resumed"
    _make(tmp_path, "resumed")
    original = read_shard(resumed, 1)
    shard_path(resumed, 1).unlink()  # as if killed while writing shard 1 ...
    shard_path(resumed, 1).with_suffix(".npz.tmp-999").write_bytes(b"partial")  # ... leaving a partial temp file
    manifest = read_manifest(resumed)
    assert manifest["complete"]
    _make(tmp_path, "resumed")
    again = read_shard(resumed, 1)
    for key, arr in original.items():
        np.testing.assert_array_equal(again[key], arr, err_msg=key)
    other = read_shard(dataset, 1)
    np.testing.assert_array_equal(other["rgb"], again["rgb"])  # and the same as another run with the seed


def test_splits_are_disjoint_and_cover_every_pair(dataset):
    parts = {s: {i for i, _ in PairDataset(dataset, s).items} for s in ("train", "val")}
    assert not parts["train"] & parts["val"]
    assert set().union(*parts.values()) == set(range(5))
    item = PairDataset(dataset, "train", views=("head",))[0]
    assert item["messy_rgb"].shape == (3, 36, 48) and item["tidy_semantic"].shape == (36, 48)


def test_contact_sheet(dataset, tmp_path):
    path = contact_sheet(dataset, tmp_path / "sheet.png", pairs=3)
    import cv2

    img = cv2.imread(str(path))
    assert img.shape == (3 * 36, 4 * 48, 3)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"pairs": 0}, "at least 1"),
        ({"pairs": 2, "views": ("kitchen",)}, "view=.kitchen.; allowed: head"),
        ({"pairs": 2, "size": (4, 4)}, "size"),
    ],
)
def test_bad_settings_are_rejected(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        GenerateConfig(**kwargs)


def test_unwritable_folder_and_other_settings_are_rejected(dataset, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ConfigError, match="cannot write"):
        generate(blocker / "ds", CFG, functools.partial(FetchTidyEnv, **SETTINGS), SETTINGS, progress=False)
    with pytest.raises(ConfigError, match="other settings"):
        generate(dataset, GenerateConfig(pairs=7, seed=3), functools.partial(FetchTidyEnv, **SETTINGS), SETTINGS)


@pytest.mark.slow
@pytest.mark.ci_subset
def test_a_run_killed_for_real_resumes_to_the_same_data(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    args = ["--pairs", "8", "--views", "top", "--size", "32x24", "--seed", "4", "--shard-size", "1"]
    args += ["--object-set", "proxy", "--objects", "2-3"]
    cmd = [sys.executable, "-m", "fetch_tidy.cli", "data", "generate"]
    subprocess.run([*cmd, "--out", str(tmp_path / "whole"), *args], check=True, capture_output=True)
    proc = subprocess.Popen([*cmd, "--out", str(tmp_path / "killed"), *args], stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while not list((tmp_path / "killed").glob("shard-00002.npz")) and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not read_manifest(tmp_path / "killed")["complete"]
    subprocess.run([*cmd, "--out", str(tmp_path / "killed"), *args], check=True, capture_output=True)
    assert not list((tmp_path / "killed").glob("*.tmp-*"))
    for i in range(8):
        a, b = read_shard(tmp_path / "whole", i), read_shard(tmp_path / "killed", i)
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=f"shard {i} {key}")
