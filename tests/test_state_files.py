"""Files a job writes for later: damaged ones are found, named, and rebuilt where they can be."""

from __future__ import annotations

import functools
import json
import shutil
from pathlib import Path

import pytest
from conftest import TINY_SETTINGS

from fetch_tidy.atomic import atomic_path, read_json
from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.data.generate import GenerateConfig, generate
from fetch_tidy.data.shards import read_manifest, shard_path
from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.errors import StateFileError
from fetch_tidy.harness.benchmark import BenchmarkConfig, run_benchmark


def _generate(out: Path) -> dict:
    cfg = GenerateConfig(pairs=6, views=("top",), size=(32, 24), seed=3, shard_size=2)
    return generate(out, cfg, functools.partial(FetchTidyEnv, **TINY_SETTINGS), dict(TINY_SETTINGS), progress=False)


@pytest.mark.parametrize("damage", ["truncated", "zero-byte", "flipped"])
def test_a_damaged_shard_is_named_and_made_again_on_rerun(tmp_path, damage):
    out = tmp_path / "d"
    first = _generate(out)
    assert sorted(first["shard_sha256"]) == ["0", "1", "2"] and first["versions"]["mujoco"]
    good = shard_path(out, 1).read_bytes()
    bad = {"truncated": good[: len(good) // 2], "zero-byte": b"", "flipped": good[:-40] + bytes(40)}[damage]
    shard_path(out, 1).write_bytes(bad)
    with pytest.raises(StateFileError, match="shard-00001.npz is damaged"):
        PairDataset(out, "all").preload()
    again = _generate(out)
    assert again["last_run"]["pairs_made"] == 2  # the damaged shard only
    assert shard_path(out, 1).read_bytes() == good  # made again, byte for byte
    assert len(PairDataset(out, "all").preload()) == 6


def test_a_damaged_manifest_names_itself_and_what_to_do(tmp_path):
    out = tmp_path / "d"
    _generate(out)
    (out / "manifest.json").write_text('{"generation": {"pairs": 6')
    with pytest.raises(StateFileError, match=r"manifest.json is damaged .*rerun `fetch-tidy data generate`"):
        read_manifest(out)
    (out / "manifest.json").unlink()  # what the message says: the intact shards are kept
    assert _generate(out)["last_run"]["pairs_made"] == 0


def test_atomic_writes_leave_the_old_file_when_interrupted(tmp_path):
    target = tmp_path / "results.json"
    target.write_text('{"old": 1}')
    with pytest.raises(KeyboardInterrupt), atomic_path(target) as tmp:
        tmp.write_text('{"new": ')
        raise KeyboardInterrupt
    assert read_json(target) == {"old": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]


def test_benchmark_reruns_a_damaged_episode_and_names_damaged_settings(tmp_path):
    cfg = BenchmarkConfig(episodes=1, seed=2, objects=(1, 1), object_set="proxy")
    first = run_benchmark(cfg, tmp_path, progress=False)
    assert first["versions"]["mujoco"] and "Versions: " in (tmp_path / "results.md").read_text()
    (tmp_path / "episodes" / "ep0000.json").write_text('{"index": 0, "succ')
    again = run_benchmark(cfg, tmp_path, progress=False)
    assert again["episodes"][0]["success"] == first["episodes"][0]["success"]
    assert json.loads((tmp_path / "episodes" / "ep0000.json").read_text())["index"] == 0
    (tmp_path / "settings.json").write_text("{")
    with pytest.raises(StateFileError, match="settings.json is damaged"):
        run_benchmark(cfg, tmp_path, progress=False)
    shutil.rmtree(tmp_path / "episodes")
