"""The ray backend: a local two-worker Ray cluster on 127.0.0.1 gives the local backend's episodes,
shards and evaluation results; a worker killed mid-task is retried and nothing is lost or doubled;
an interrupted run resumes. Skipped where Ray is not installed (pip install 'fetch-tidy[ray]')."""

from __future__ import annotations

import functools
import json
import os
import secrets
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from fetch_tidy.data.generate import GenerateConfig, generate
from fetch_tidy.data.shards import read_manifest, shard_path
from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.errors import ConfigError
from fetch_tidy.harness.benchmark import BenchmarkConfig, run_benchmark
from fetch_tidy.harness.records import TIMING_FIELDS
from fetch_tidy.parallel import BackendConfig

ray = pytest.importorskip("ray", reason="the ray backend's tests need Ray: pip install 'fetch-tidy[ray]'")

SETTINGS = {"object_set": "proxy", "min_objects": 2, "max_objects": 3, "control": "joint", "arm_start": "tucked"}
SUMMARY_TIMES = ("planning_time_median_s", "planning_time_p95_s", "episode_wall_time_median_s", "by_object_count")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A Ray head on 127.0.0.1 with two CPUs (two worker processes at a time); its address.

    Ray's token authentication wants a token before ``ray start`` (a fresh machine has none), so
    the head and this test's driver share one made for the test (``RAY_AUTH_TOKEN_PATH``)."""
    token = tmp_path_factory.mktemp("ray") / "auth_token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    before = os.environ.get("RAY_AUTH_TOKEN_PATH")
    os.environ["RAY_AUTH_TOKEN_PATH"] = str(token)
    port = _free_port()
    exe = Path(sys.executable).with_name("ray")
    cmd = [str(exe), "start", "--head", "--block", "--node-ip-address=127.0.0.1", f"--port={port}"]
    cmd += ["--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats"]
    log = token.with_name("ray_start.log")
    with log.open("wb") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    address = f"127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"`ray start` exited with {proc.returncode}: {log.read_text(errors='replace')[-2000:]}")
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            break
        except OSError:
            time.sleep(0.5)
    else:
        pytest.fail("the Ray head did not open its port in 120 s")
    time.sleep(3)  # the raylet registers after the GCS opens its port
    yield address
    os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
    if before is None:
        os.environ.pop("RAY_AUTH_TOKEN_PATH", None)
    else:
        os.environ["RAY_AUTH_TOKEN_PATH"] = before


def _strip(records):
    return [{k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in records]


def _generate(root, cfg):
    return generate(root, cfg, functools.partial(FetchTidyEnv, **SETTINGS), SETTINGS, progress=False)


@pytest.mark.slow
@pytest.mark.ci_subset
def test_ray_gives_the_local_backends_episodes_and_shards(cluster, tmp_path):
    cfg = BenchmarkConfig(episodes=2, seed=7, objects=(2, 3), object_set="proxy")
    local = run_benchmark(cfg, tmp_path / "local", progress=False)
    on_ray = run_benchmark(
        BenchmarkConfig(**{**cfg.__dict__, "backend": "ray", "address": cluster, "video_episodes": (1,)}),
        tmp_path / "ray",
        progress=False,
    )
    assert _strip(on_ray["episodes"]) == _strip(local["episodes"])
    film = Path(on_ray["episodes"][1]["video"])  # filmed where the task ran, written by the driver
    assert film.parent == tmp_path / "ray" / "videos" and film.stat().st_size > 1000
    same = {k: v for k, v in local["summary"].items() if k not in SUMMARY_TIMES}
    assert {k: on_ray["summary"][k] for k in same} == same
    assert on_ray["run"]["backend"] == "ray" and on_ray["run"]["nodes"] == 1 and on_ray["run"]["cpus"] == 2
    assert local["run"]["backend"] == "local"
    assert "Ran on: ray (1 node, 2 CPUs)" in (tmp_path / "ray" / "results.md").read_text()

    pairs = GenerateConfig(pairs=4, views=("top",), size=(48, 36), seed=5, shard_size=2)
    a = _generate(tmp_path / "pairs_local", pairs)
    b = _generate(tmp_path / "pairs_ray", GenerateConfig(**{**pairs.__dict__, "backend": "ray", "address": cluster}))
    assert b["shard_sha256"] == a["shard_sha256"] and len(a["shard_sha256"]) == 2
    assert b["generation"] == a["generation"]  # where it ran is not part of what it holds
    assert b["last_run"]["backend"] == "ray" and b["last_run"]["pairs_made"] == 4


def _running(task: str) -> list[int]:
    """PIDs of Ray worker processes now running ``task`` (their title is ``ray::TASK``)."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                title = (d / "cmdline").read_bytes().split(b"\0")[0].decode(errors="replace")
            except OSError:
                continue
            if title.startswith(f"ray::{task}"):
                pids.append(int(d.name))
    return pids


@pytest.mark.slow
def test_a_killed_worker_is_retried_and_nothing_is_lost_or_doubled(cluster, tmp_path):
    cfg = GenerateConfig(pairs=6, views=("top",), size=(48, 36), seed=9, shard_size=1)
    reference = _generate(tmp_path / "local", cfg)
    killed: list[int] = []

    def kill_one() -> None:
        deadline = time.monotonic() + 120
        while not killed and time.monotonic() < deadline:
            for pid in _running("_make_shard"):
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                break
            time.sleep(0.05)

    killer = threading.Thread(target=kill_one)
    killer.start()
    on_ray = _generate(tmp_path / "ray", GenerateConfig(**{**cfg.__dict__, "backend": "ray", "address": cluster}))
    killer.join()
    assert killed, "no worker was running a shard to kill"
    assert on_ray["complete"] and on_ray["shard_sha256"] == reference["shard_sha256"]
    assert on_ray["last_run"]["pairs_made"] == 6
    files = sorted(p.name for p in (tmp_path / "ray").glob("shard-*.npz"))
    assert files == sorted(shard_path(tmp_path / "ray", i).name for i in range(6))

    # Interrupted at the driver (here: a shard lost after it was written): a rerun makes only what is missing.
    shard_path(tmp_path / "ray", 4).unlink()
    again = _generate(tmp_path / "ray", GenerateConfig(**{**cfg.__dict__, "backend": "ray", "address": cluster}))
    assert again["last_run"]["pairs_made"] == 1 and again["shard_sha256"] == reference["shard_sha256"]
    assert read_manifest(tmp_path / "ray")["complete"]


def test_a_cluster_that_is_not_there_is_a_clear_error():
    with pytest.raises(ConfigError, match="cannot start or join Ray at 127.0.0.1:1"):
        BackendConfig("ray", address="127.0.0.1:1").make()


@pytest.mark.slow
def test_the_evaluation_on_ray_gives_the_local_tables(cluster, tmp_path):
    from fetch_tidy.cli import main
    from fetch_tidy.scene.tidy import TidyStyle

    sets = []
    for k, style in enumerate(("rows", "columns")):
        kwargs = {**SETTINGS, "tidy_style": TidyStyle(arrangement=style)}
        cfg = GenerateConfig(pairs=10, views=("top",), size=(128, 96), seed=40 + k, shard_size=5)
        root = tmp_path / style
        make = functools.partial(FetchTidyEnv, **kwargs)
        generate(root, cfg, make, {**SETTINGS, "tidy_style": style}, progress=False)
        sets.append(str(root))
    args = ["evaluate", "imagine", "--data", *sets, "--imaginers", "rule", "--latency-images", "0"]
    assert main([*args, "--out", str(tmp_path / "local")]) == 0
    assert main([*args, "--out", str(tmp_path / "ray"), "--backend", "ray", "--address", cluster]) == 0
    local, on_ray = (json.loads((tmp_path / k / "results.json").read_text()) for k in ("local", "ray"))
    assert on_ray["summary"] == local["summary"] and on_ray["by_set"] == local["by_set"]
    assert on_ray["run"]["backend"] == "ray" and local["run"]["backend"] == "local"
    assert on_ray["run"]["tasks"] == 2 and on_ray["run"]["wall_time_s"] > 0  # one chunk per set (no timing)
    assert (tmp_path / "ray" / "results.md").read_text() == (tmp_path / "local" / "results.md").read_text()


@pytest.mark.slow
def test_a_task_no_node_can_hold_is_refused_instead_of_waiting(cluster):
    from fetch_tidy.parallel import Resources

    with BackendConfig("ray", address=cluster).make() as backend:
        assert dict(backend.run(abs, [-3], Resources(cpus=1))) == {0: 3}
        with pytest.raises(ConfigError, match="needs 3 CPUs and 0 GPUs on one node"):
            list(backend.run(abs, [-3], Resources(cpus=3)))
        with pytest.raises(ConfigError, match="1 GPUs"):
            list(backend.run(abs, [-3], Resources(cpus=1, gpus=1)))
