"""Backends (fetch_tidy.parallel): settings checked with a message, Ray optional, the local backend's order."""

from __future__ import annotations

import os
import sys

import pytest

from fetch_tidy.errors import ConfigError
from fetch_tidy.parallel import BackendConfig, Resources


def _square(x: int) -> int:
    return x * x


def test_backend_settings_are_checked_with_a_message():
    with pytest.raises(ConfigError, match="allowed: local, ray"):
        BackendConfig("dask")
    with pytest.raises(ConfigError, match="--backend ray"):
        BackendConfig("local", address="127.0.0.1:6379")
    with pytest.raises(ConfigError, match="not both"):
        BackendConfig("ray", workers=2, address="127.0.0.1:6379")
    with pytest.raises(ConfigError, match="at least 1"):
        BackendConfig("local", workers=0)
    with pytest.raises(ConfigError, match="cpus > 0"):
        Resources(cpus=0)


def test_without_ray_installed_the_ray_backend_says_how_to_get_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails, as where it is not installed
    with pytest.raises(ConfigError, match=r"pip install 'fetch-tidy\[ray\]'"):
        BackendConfig("ray").make()


@pytest.mark.parametrize("workers, fresh", [(1, False), (2, False), (2, True)])
def test_the_local_backend_runs_every_job_once(workers, fresh):
    with BackendConfig("local", workers=workers).make() as backend:
        got = dict(backend.run(_square, list(range(5)), fresh_process=fresh))
        assert backend.describe()["backend"] == "local"
    assert got == {i: i * i for i in range(5)}


def test_the_cli_refuses_an_address_for_the_local_backend(capsys):
    from fetch_tidy.cli import main

    code = main(["benchmark", "--episodes", "1", "--object-set", "proxy", "--address", "127.0.0.1:6379"])
    assert code != 0
    assert "--backend ray" in capsys.readouterr().err


def test_the_package_and_its_commands_do_not_import_ray():
    import subprocess

    code = (
        "import sys, fetch_tidy.cli, fetch_tidy.parallel, fetch_tidy.data.generate;"
        "import fetch_tidy.harness.benchmark, fetch_tidy.imagine.evaluation.evaluate;"
        "fetch_tidy.cli.build_parser();"
        "assert 'ray' not in sys.modules, 'ray imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_without_an_address_ray_joins_a_live_local_instance_and_passes_over_a_stale_one(monkeypatch, tmp_path):
    import socket

    from fetch_tidy.parallel.ray_backend import _local_instance

    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    monkeypatch.setenv("RAY_TMPDIR", str(tmp_path))
    assert _local_instance(None) == "local"  # no instance named
    (tmp_path / "ray").mkdir()
    with socket.socket() as live:
        live.bind(("127.0.0.1", 0))
        live.listen()
        address = f"127.0.0.1:{live.getsockname()[1]}"
        (tmp_path / "ray" / "ray_current_cluster").write_text(address)
        assert _local_instance(None) == address
        assert _local_instance(2) == "local"  # given a CPU count: a new instance of that many
    assert _local_instance(None) == "local"  # the named instance is gone


def _dies_on_one(i):
    if i == 1:
        os._exit(9)  # a worker killed (out of memory, a crash in native code)
    return i


@pytest.mark.parametrize("fresh", [True, False])
def test_a_worker_that_dies_ends_the_run_with_an_error_not_a_wait(fresh):
    from fetch_tidy.errors import WorkerDiedError

    got = []
    with pytest.raises(WorkerDiedError, match="ended without a result while running task"):
        with BackendConfig("local", 2).make() as backend:
            for i, value in backend.run(_dies_on_one, [0, 1, 2, 3], Resources(cpus=1), fresh_process=fresh):
                got.append((i, value))
    assert all(i == v and i != 1 for i, v in got)
