"""Failure paths: what an adversarial user or a failing machine does gets a clear error or a clean
recovery, and nothing broken is reported as written."""

from __future__ import annotations

import errno
import functools
import json
import math
import tarfile

import numpy as np
import pytest
from conftest import TINY_SETTINGS
from gymnasium.error import ResetNeeded

from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.data.generate import GenerateConfig, generate
from fetch_tidy.data.shards import read_manifest, shard_path
from fetch_tidy.envs import FetchTidyConfig, FetchTidyEnv, compute_reward
from fetch_tidy.errors import (
    ConfigError,
    DownloadError,
    InvalidActionError,
    InvalidGoalError,
    SceneError,
    StateFileError,
    WeightsError,
)
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import TidyStyle


@pytest.fixture(scope="module")
def env():
    e = FetchTidyEnv(object_set="proxy", min_objects=2, max_objects=3)
    yield e
    e.close()


# ---------------------------------------------------------------------------- the reward
def test_a_nan_achieved_goal_is_no_success():
    goal = np.zeros(6)
    assert compute_reward(goal, goal, 0.03, "sparse") == 0.0
    for bad in (np.array([math.nan, 0, 0, 0, 0, 0]), np.array([0, 0, 0, 0, math.inf, 0])):
        with pytest.raises(InvalidGoalError, match="achieved_goal holds .* at index"):
            compute_reward(bad, goal, 0.03, "sparse")
        with pytest.raises(InvalidGoalError, match="desired_goal holds"):
            compute_reward(goal, bad, 0.03, "dense")
    batch = np.zeros((4, 6))
    batch[2, 1] = math.nan  # one relabelled row of a batch
    with pytest.raises(InvalidGoalError, match=r"index \(2, 1\)"):
        compute_reward(batch, np.zeros((4, 6)), 0.03, "sparse")


@pytest.mark.parametrize("bad", [(0.0, 0.0), (None, None), "abc", 5.0, [[1, 2], [3]]])
def test_goals_that_are_not_goal_vectors_are_refused(bad):
    with pytest.raises(InvalidGoalError, match="achieved_goal"):
        compute_reward(bad, np.zeros(6), 0.03, "sparse")


def test_the_env_reward_checks_its_slot_count(env):
    obs, info = env.reset(seed=0)
    assert env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) in (0.0, -1.0)
    with pytest.raises(InvalidGoalError, match=r"shape \(6,\); its last axis must be 9 \(3 slots x 3\) values"):
        env.compute_reward(np.zeros(6), np.zeros(6), info)


# ---------------------------------------------------------------------------- settings and edges
UNBOUNDED = [
    ({"n_substeps": 10**9}, "n_substeps=1000000000; allowed: a whole number >= 1 and <= 500"),
    ({"settle_speed": 1e9}, "settle_speed=1000000000.0"),
    ({"settle_max_steps": 10**9}, "settle_max_steps"),
    ({"texture_size": 10**6}, "texture_size"),
    ({"table": Table(height=0.42)}, None),
    ({"config": "abc"}, "config='abc'; must be a FetchTidyConfig"),
]


@pytest.mark.parametrize(("kwargs", "words"), UNBOUNDED, ids=[next(iter(k)) for k, _ in UNBOUNDED])
def test_settings_without_an_upper_bound_are_refused(kwargs, words):
    if words is None:
        FetchTidyConfig(**kwargs)  # an ordinary table is fine
        return
    with pytest.raises(ConfigError, match=words.replace("(", r"\(").replace(")", r"\)")):
        if "config" in kwargs:
            FetchTidyEnv(config=kwargs["config"])
        else:
            FetchTidyConfig(**kwargs)


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda: Table(height=math.nan), "table height=nan"),
        (lambda: Table(half_size="ab"), "table half_size='ab'; must be a list or tuple"),
        (lambda: Table(half_size=(math.inf, math.inf)), "table half_size=inf"),
        (lambda: Table(center=(math.nan, 0.0)), "table center=nan"),
        (lambda: Table(margin=math.nan), "table margin=nan"),
        (lambda: Table(reach=(0.7, 0.3)), "need 0 < min < max"),
        (lambda: TidyStyle(gap="a"), "tidy gap='a'; must be a number"),
        (lambda: TidyStyle(gap=math.nan), "tidy gap=nan"),
        (lambda: TidyStyle(row_gap=-0.1), "tidy row_gap=-0.1"),
    ],
)
def test_table_and_style_settings_blame_themselves(make, words):
    with pytest.raises(ConfigError, match=words.replace("(", r"\(").replace(")", r"\)")):
        make()


def test_the_edges_of_the_env_answer_clearly(env):
    fresh = FetchTidyEnv(object_set="proxy", min_objects=2, max_objects=3)
    with pytest.raises(ResetNeeded, match=r"step\(\) before reset\(\)"):
        fresh.step(np.zeros(9))
    fresh.close()
    for options in ("abc", [1, 2], 5):
        with pytest.raises(ConfigError, match="options=.*must be a dict"):
            env.reset(seed=0, options=options)
    with pytest.raises(ConfigError, match="the objects set the count"):
        env.reset(seed=0, options={"objects": ["004_sugar_box"], "n_objects": 3})
    env.reset(seed=0)
    for action, words in (("abc", "is not numbers"), ([[1, 2], [3]], "is not numbers"), ([None] * 9, "NaN")):
        with pytest.raises(InvalidActionError, match=words):
            env.step(action)
    for w, h in ((64.5, 48), ("64", 48), (64, None)):
        with pytest.raises(ConfigError, match="render size"):
            env.render_images("head", w, h)
    with pytest.raises(SceneError, match="arrange"):
        env.arrange("abc")
    with pytest.raises(ConfigError, match="attach slot=1.5; must be a whole number"):
        env.attach(1.5)


def test_a_cache_dir_that_is_a_file_is_named(tmp_path):
    f = tmp_path / "cache"
    f.write_text("not a folder")
    with pytest.raises(ConfigError, match="cache_dir .* is a file"):
        FetchTidyEnv(object_set="proxy", cache_dir=str(f))


# ---------------------------------------------------------------------------- datasets
def _generate(out):
    cfg = GenerateConfig(pairs=6, views=("top",), size=(32, 24), seed=3, shard_size=2)
    return generate(out, cfg, functools.partial(FetchTidyEnv, **TINY_SETTINGS), dict(TINY_SETTINGS), progress=False)


def test_a_swapped_or_foreign_shard_is_named(tmp_path):
    out = tmp_path / "d"
    _generate(out)
    good = shard_path(out, 1).read_bytes()
    shard_path(out, 1).write_bytes(shard_path(out, 0).read_bytes())  # a copy of another shard
    with pytest.raises(StateFileError, match="shard-00001.npz is damaged or replaced"):
        PairDataset(out, "all").preload()
    np.savez(shard_path(out, 1), pictures=np.zeros(3))  # a foreign .npz under the shard's name
    manifest = read_manifest(out)
    manifest["shard_sha256"].pop("1")
    (out / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(StateFileError, match="records no SHA-256 of shard 1"):
        PairDataset(out, "all").preload()
    shard_path(out, 1).write_bytes(good)


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [("pairs", "six", "generation.pairs='six'"), ("views", "top", "generation.views='top'"), ("size", [32], "size")],
)
def test_a_manifest_with_wrong_field_types_is_named(tmp_path, field, value, words):
    out = tmp_path / "d"
    _generate(out)
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["generation"][field] = value
    (out / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(StateFileError, match=f"manifest.json is damaged .*{words}"):
        PairDataset(out, "all")


# ---------------------------------------------------------------------------- broken files
def test_a_video_ffmpeg_could_not_finish_is_not_reported_written(tmp_path, monkeypatch):
    from fetch_tidy import video

    frames = [np.zeros((32, 32, 3), np.uint8)] * 5
    out = tmp_path / "v.mp4"
    assert video.write_mp4(frames, out, 10) == 5 and video.mp4_problem(out) is None
    before = out.read_bytes()
    real = video.imageio.get_writer

    class Quitter:  # ffmpeg on a full disk: it stops writing, exits, and nobody is told
        def __init__(self, path, **kw):
            self.inner, self.path = real(path, **kw), path

        def append_data(self, frame):
            self.inner.append_data(frame)

        def close(self):
            self.inner.close()
            data = open(self.path, "rb").read()
            open(self.path, "wb").write(data[: len(data) // 2])

    monkeypatch.setattr(video.imageio, "get_writer", Quitter)
    with pytest.raises(OSError) as err:
        video.write_mp4(frames, out, 10)
    assert err.value.filename == str(out) and err.value.errno in (errno.EIO, errno.ENOSPC)
    assert out.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["v.mp4"]


def test_a_full_disk_while_writing_weights_is_a_disk_error(tmp_path, monkeypatch):
    import torch

    from fetch_tidy import atomic

    def full(obj, f):
        raise RuntimeError("[enforce fail at inline_container.cc:778] . PytorchStreamWriter failed writing file")

    monkeypatch.setattr(torch, "save", full)
    monkeypatch.setattr(atomic.shutil, "disk_usage", lambda _p: type("U", (), {"free": 0})())
    target = tmp_path / "w.pt"
    target.write_bytes(b"old")
    with pytest.raises(OSError) as err:
        atomic.write_torch(target, {"a": 1})
    assert err.value.errno == errno.ENOSPC and err.value.filename == str(target)
    assert target.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["w.pt"]


def test_crafted_weights_are_refused(tmp_path):
    import torch

    from fetch_tidy.imagine.weights import FORMAT, load_weights

    for payload, words in (
        ({"format": FORMAT, "state_dict": {}}, "has no kind"),
        ({"format": FORMAT, "kind": "segmenter", "state_dict": {}}, "has no kwargs"),
        ({"format": FORMAT, "kind": "segmenter", "kwargs": {}, "state_dict": {"w": [1.0]}}, "non-tensors"),
    ):
        torch.save(payload, tmp_path / "w.pt")
        with pytest.raises(WeightsError, match=words):
            load_weights(tmp_path / "w.pt")
    (tmp_path / "m.json").write_text("{}")
    with pytest.raises(WeightsError, match="cannot be read as a torch file") as err:
        load_weights(tmp_path / "m.json")
    assert "delete" not in str(err.value)


# ---------------------------------------------------------------------------- caches
def test_damaged_cache_entries_are_made_again(tmp_path, caplog, ycb_dir):
    from fetch_tidy.scene.meshes import decimated_mesh, mesh_bounds

    mesh = next((ycb_dir / "meshes").glob("*.msh"))
    good = decimated_mesh(mesh, 500, tmp_path)
    whole = good.read_bytes()
    good.write_bytes(whole[: len(whole) // 2])  # truncated: MuJoCo would fail on it at every later run
    assert decimated_mesh(mesh, 500, tmp_path) == good and good.read_bytes() == whole
    lo, hi = mesh_bounds(mesh, tmp_path)
    entry = next((tmp_path / "bounds").glob("*.json"))
    entry.write_text('{"min": [0, 0')
    again = mesh_bounds(mesh, tmp_path)
    assert np.allclose(again[0], lo) and np.allclose(again[1], hi)
    assert "damaged" in caplog.text and "making it again" in caplog.text
    FetchTidyEnv(object_set="ycb", ycb_dir=str(ycb_dir), cache_dir=str(tmp_path)).close()  # builds from the cache


# ---------------------------------------------------------------------------- downloads
def _mirror(tmp_path, official_ycb, name="005_tomato_soup_can"):
    src = official_ycb(tmp_path / "src")
    mirror = tmp_path / "mirror"
    mirror.mkdir(exist_ok=True)
    with tarfile.open(mirror / f"{name}_google_16k.tgz", "w:gz") as tar:
        tar.add(src / name, arcname=name)
    return mirror


def test_a_download_that_differs_from_the_recorded_one_is_refused(tmp_path, official_ycb):
    from fetch_tidy.scene import download

    assert download.YCB_BASE_URL.startswith("https://")
    mirror = _mirror(tmp_path, official_ycb)
    out = tmp_path / "out"
    download.download_ycb(out, ["005_tomato_soup_can"], base_url=mirror.as_uri())
    archive = mirror / "005_tomato_soup_can_google_16k.tgz"
    with tarfile.open(archive, "w:gz") as tar:  # the "same" archive, other bytes
        tar.add(tmp_path / "src" / "005_tomato_soup_can", arcname="005_tomato_soup_can", recursive=True)
        tar.add(tmp_path / "src", arcname="extra")
    with pytest.raises(DownloadError, match="downloads.json of an earlier download"):
        download.download_ycb(out, ["005_tomato_soup_can"], base_url=mirror.as_uri(), force=True)
    assert (out / "005_tomato_soup_can" / "google_16k" / "textured.obj").is_file()  # the verified copy stays


def test_an_oversized_download_is_refused(tmp_path, official_ycb, monkeypatch):
    from fetch_tidy.scene import download

    mirror = _mirror(tmp_path, official_ycb)
    monkeypatch.setattr(download, "MAX_ARCHIVE_BYTES", 100)
    with pytest.raises(DownloadError, match="an archive is at most 100"):
        download.download_ycb(tmp_path / "out", ["005_tomato_soup_can"], base_url=mirror.as_uri())
    assert not (tmp_path / "out" / "005_tomato_soup_can").exists()


def test_a_folder_that_records_its_files_is_checked_against_the_record(tmp_path):
    import shutil

    from fetch_tidy.errors import ObjectSetError
    from fetch_tidy.scene.compact_set import compact_dir

    assert "sha256" in json.loads((compact_dir() / "objects.json").read_text())["objects"]["004_sugar_box"]
    copy = tmp_path / "ycb"
    shutil.copytree(compact_dir(), copy)
    FetchTidyEnv(object_set="ycb", ycb_dir=str(copy), cache_dir=str(tmp_path / "c")).close()
    mesh = next((copy / "meshes").glob("*.msh"))
    mesh.write_bytes(mesh.read_bytes()[:-8])
    with pytest.raises(ObjectSetError, match=f"not as its objects.json records them .*: meshes/{mesh.name}"):
        FetchTidyEnv(object_set="ycb", ycb_dir=str(copy), cache_dir=str(tmp_path / "c"))
