"""Both object sources behind one interface: every object loads and rests upright on the table."""

from __future__ import annotations

import json
import shutil
import tarfile
from pathlib import Path

import numpy as np
import pytest

from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.errors import ConfigError, DownloadError, ObjectSetError, UnknownNameError
from fetch_tidy.geometry import quat_tilt
from fetch_tidy.scene.catalog import OBJECT_NAMES, object_info
from fetch_tidy.scene.compact_set import compact_dir, make_compact_set, verify_compact_set
from fetch_tidy.scene.download import download_ycb
from fetch_tidy.scene.object_sets import find_ycb_dir, load_library
from fetch_tidy.scene.ycb_folder import YCB_ENV, detect_layout


def _assert_each_object_rests_upright(env: FetchTidyEnv) -> None:
    for name in OBJECT_NAMES:
        env.reset(seed=0, options={"objects": [name]})
        a = env.scene.slot_qpos[0]
        for _ in range(25):  # one more simulated second
            env.step(np.append(env.data.qpos[env.scene.qpos_planning], 1.0))
        q = env.data.qpos[a : a + 7]
        assert abs(q[2] - env.config.table.height) < 0.005, (name, q[2])
        assert quat_tilt(q[3:]) < 0.1, name  # the drill's hull rests 4.5 degrees off flat
        assert env.config.table.reachable(q[0], q[1]), name
        assert env.scene.slot_class[0] == name
        mass = env.model.body_mass[env.scene.slot_bodies[0]]
        assert mass == pytest.approx(env.scene.library.models[name].mass)


def test_every_proxy_object_rests_upright(cache_dir):
    env = FetchTidyEnv(object_set="proxy", objects=OBJECT_NAMES, min_objects=1, max_objects=2, cache_dir=cache_dir)
    assert env.scene.library.kind == "proxy"
    _assert_each_object_rests_upright(env)
    env.close()


def test_every_ycb_object_rests_upright(ycb_dir, cache_dir):
    env = FetchTidyEnv(
        object_set="ycb", ycb_dir=ycb_dir, objects=OBJECT_NAMES, min_objects=1, max_objects=2, cache_dir=cache_dir
    )
    assert env.scene.library.kind == "ycb"
    _, info = env.reset(seed=0)
    assert info["object_set"] == "ycb"
    _assert_each_object_rests_upright(env)
    env.close()


def test_ycb_textures_are_downscaled_and_cached(ycb_dir, cache_dir):
    lib = load_library("ycb", ("005_tomato_soup_can",), ycb_dir, cache_dir, texture_size=256)
    tex = lib.models["005_tomato_soup_can"].meshes["005_tomato_soup_can"].texture
    assert tex is not None and tex.parent.parent == cache_dir and tex.is_file()
    import cv2

    assert max(cv2.imread(str(tex)).shape[:2]) == 256


def test_proxy_sizes_match_the_catalogue():
    lib = load_library("proxy", OBJECT_NAMES, None, Path("/nonexistent"))
    for name, model in lib.models.items():
        info = object_info(name)
        top = max(p.pos[2] + (p.size[2] if p.type == "box" else p.size[1]) for p in model.collision)
        assert top == pytest.approx(info.height, abs=1e-6), name
        assert model.mass == info.mass


def test_official_layout_reader(tmp_path, cache_dir, official_ycb):
    root = official_ycb(tmp_path / "ycb")
    assert detect_layout(root) == "google_16k"
    lib = load_library("ycb", ("005_tomato_soup_can",), root, cache_dir)
    model = lib.models["005_tomato_soup_can"]
    # Re-centred: the fixture's footprint is off-centre by (0.01, -0.02) and 5 mm above z = 0.
    assert model.visual[0].pos == pytest.approx((-0.01, 0.02, -0.005))
    assert model.collision[0].type == "cylinder"
    assert model.collision[0].size == pytest.approx((0.033, 0.05))
    env = FetchTidyEnv(
        object_set="ycb",
        ycb_dir=root,
        objects=("005_tomato_soup_can",),
        min_objects=1,
        max_objects=1,
        cache_dir=cache_dir,
    )
    env.reset(seed=0)
    a = env.scene.slot_qpos[0]
    assert abs(env.data.qpos[a + 2] - env.config.table.height) < 0.005
    env.close()


def test_auto_uses_the_given_folder_else_the_shipped_compact_copy(tmp_path, cache_dir, official_ycb):
    root = official_ycb(tmp_path / "ycb")
    assert load_library("auto", ("005_tomato_soup_can",), root, cache_dir).kind == "ycb"
    assert find_ycb_dir(None, {YCB_ENV: str(root)}, cache_dir) == root
    shipped = find_ycb_dir(None, {}, tmp_path / "empty-cache")
    assert shipped == compact_dir()
    lib = load_library("auto", ("005_tomato_soup_can",), shipped, cache_dir)
    assert lib.kind == "ycb" and "compact copy" in lib.describe()
    assert load_library("proxy", ("005_tomato_soup_can",), shipped, cache_dir).kind == "proxy"


def test_a_failed_download_never_breaks_the_default_env(tmp_path, monkeypatch):
    """An empty or partial download in the cache (a failed ``assets ycb``) is passed over for the shipped copy."""
    monkeypatch.delenv(YCB_ENV, raising=False)
    cache = tmp_path / "cache"
    (cache / "ycb").mkdir(parents=True)
    assert find_ycb_dir(None, {}, cache) == compact_dir()
    env = FetchTidyEnv(min_objects=1, max_objects=2, cache_dir=cache)
    env.reset(seed=0)
    assert "compact copy" in env.scene.library.describe()
    env.close()


def test_the_shipped_compact_copy_is_intact_and_small():
    assert verify_compact_set(compact_dir()) == []
    index = json.loads((compact_dir() / "objects.json").read_text())
    assert sorted(index["objects"]) == sorted(OBJECT_NAMES)
    size = sum(f.stat().st_size for f in compact_dir().rglob("*") if f.is_file())
    assert size < 5e6


def test_the_compact_copy_is_remade_byte_for_byte_from_the_full_set(tmp_path, full_ycb_dir):
    remade = make_compact_set(full_ycb_dir, tmp_path / "ycb", tmp_path / "cache")
    assert remade["objects"] == json.loads((compact_dir() / "objects.json").read_text())["objects"]
    # Its bodies are the ones the env builds from the full-size set.
    full = load_library("ycb", OBJECT_NAMES, full_ycb_dir, tmp_path / "cache").models
    compact = load_library("ycb", OBJECT_NAMES, compact_dir(), tmp_path / "cache").models
    for name in OBJECT_NAMES:
        assert (full[name].visual, full[name].collision, full[name].mass) == (
            compact[name].visual,
            compact[name].collision,
            compact[name].mass,
        ), name


def test_missing_or_malformed_ycb_folder_errors(tmp_path, cache_dir, official_ycb):
    with pytest.raises(ObjectSetError, match="does not exist"):
        load_library("ycb", ("005_tomato_soup_can",), tmp_path / "nope", cache_dir)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ObjectSetError, match="not a YCB folder"):
        load_library("auto", ("005_tomato_soup_can",), tmp_path / "empty", cache_dir)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "objects.json").write_text("{not json")
    with pytest.raises(ObjectSetError, match="malformed"):
        load_library("ycb", ("005_tomato_soup_can",), bad, cache_dir)
    (bad / "objects.json").write_text(json.dumps({"objects": {"005_tomato_soup_can": {"mesh": "m.msh"}}}))
    with pytest.raises(ObjectSetError, match="malformed"):
        load_library("ycb", ("005_tomato_soup_can",), bad, cache_dir)
    root = official_ycb(tmp_path / "partial")
    with pytest.raises(ObjectSetError, match="lacks 003_cracker_box"):
        load_library("ycb", ("003_cracker_box",), root, cache_dir)
    with pytest.raises(ConfigError, match="needs a YCB folder"):
        load_library("ycb", ("003_cracker_box",), None, cache_dir)


def _local_mirror(tmp_path: Path, official_ycb) -> Path:
    """A folder laid out like the YCB download site, holding NAME_google_16k.tgz for the soup can."""
    src = official_ycb(tmp_path / "src")
    mirror = tmp_path / "mirror"
    mirror.mkdir()
    with tarfile.open(mirror / "005_tomato_soup_can_google_16k.tgz", "w:gz") as tar:
        tar.add(src / "005_tomato_soup_can", arcname="005_tomato_soup_can")
    return mirror


def test_download_from_a_local_mirror(tmp_path, official_ycb):
    mirror = _local_mirror(tmp_path, official_ycb)
    out = tmp_path / "out"
    done = download_ycb(out, ["005_tomato_soup_can"], base_url=mirror.as_uri())
    assert done == [out / "005_tomato_soup_can"]
    assert (out / "005_tomato_soup_can" / "google_16k" / "textured.obj").is_file()
    assert detect_layout(out) == "google_16k"
    shutil.rmtree(mirror)  # already present: kept, nothing fetched
    assert download_ycb(out, ["005_tomato_soup_can"], base_url=mirror.as_uri()) == done
    with pytest.raises(DownloadError, match="could not fetch"):
        download_ycb(out, ["003_cracker_box"], base_url=mirror.as_uri())
    assert not (out / "003_cracker_box").exists()


def test_damaged_or_incomplete_archives_leave_nothing(tmp_path, official_ycb):
    mirror = _local_mirror(tmp_path, official_ycb)
    good = mirror / "005_tomato_soup_can_google_16k.tgz"
    data = good.read_bytes()
    out = tmp_path / "out"
    good.write_bytes(data[: len(data) // 2])  # truncated
    with pytest.raises(DownloadError, match="not a complete"):
        download_ycb(out, ["005_tomato_soup_can"], base_url=mirror.as_uri())
    good.write_bytes(data)
    with pytest.raises(DownloadError, match="expected 1 bytes"):
        download_ycb(out, ["005_tomato_soup_can"], base_url=mirror.as_uri(), known={"005_tomato_soup_can": (1, "0")})
    src = official_ycb(tmp_path / "notex")
    (src / "005_tomato_soup_can" / "google_16k" / "texture_map.png").unlink()
    with tarfile.open(good, "w:gz") as tar:
        tar.add(src / "005_tomato_soup_can", arcname="005_tomato_soup_can")
    with pytest.raises(DownloadError, match="texture_map.png"):
        download_ycb(out, ["005_tomato_soup_can"], base_url=mirror.as_uri())
    assert not out.exists()  # nothing that could read as a YCB folder
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".ycb-download")] == []
    # a killed run's temporary folder is cleared by the next run
    (tmp_path / ".ycb-download-out-killed").mkdir()
    with pytest.raises(DownloadError):
        download_ycb(out, ["005_tomato_soup_can"], base_url=mirror.as_uri())
    assert not (tmp_path / ".ycb-download-out-killed").exists()
    with pytest.raises(UnknownNameError, match="no objects given"):
        download_ycb(out, [], base_url=mirror.as_uri())


def test_cli_assets_ycb_from_a_local_mirror(tmp_path, official_ycb, capsys):
    from fetch_tidy.cli import main

    mirror = _local_mirror(tmp_path, official_ycb)
    out = tmp_path / "ycb"
    rc = main(["assets", "ycb", "--out", str(out), "--objects", "005_tomato_soup_can", "--base-url", mirror.as_uri()])
    assert rc == 0
    assert "1 YCB objects" in capsys.readouterr().out
    assert detect_layout(out) == "google_16k"
    assert main(["assets", "ycb", "--out", str(out), "--objects", "banana"]) == 2
    assert main(["assets", "ycb", "--out", str(out), "--objects", ""]) == 2
    record = json.loads((out / "downloads.json").read_text())
    assert len(record["005_tomato_soup_can"]["sha256"]) == 64
