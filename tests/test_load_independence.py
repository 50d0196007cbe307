"""An episode's record is the same on an idle and on a busy machine (budgets count work, not seconds)."""

from __future__ import annotations

import multiprocessing as mp

import pytest

from fetch_tidy.harness.benchmark import BenchmarkConfig, run_benchmark

#: Fields that measure the machine, not the episode.
TIMES = {"planning_times_s", "planning_wall_time_s", "step_wall_time_s", "episode_wall_time_s"}


def _hog(stop) -> None:  # a process that keeps a core busy until told to stop
    x = 0
    while not stop.is_set():
        x = (x * 31 + 7) % 1000003


def _outcome(record: dict) -> dict:
    return {k: v for k, v in record.items() if k not in TIMES}


@pytest.mark.slow
def test_an_episode_records_the_same_under_cpu_load(tmp_path):
    # Each run in a fresh worker process, as the benchmark runs every episode.
    cfg = BenchmarkConfig(agent="oracle", episodes=1, seed=11, objects=(4, 4), object_set="proxy")
    (idle,) = run_benchmark(cfg, tmp_path / "idle", progress=False)["episodes"]
    ctx = mp.get_context("spawn")
    stop = ctx.Event()
    hogs = [ctx.Process(target=_hog, args=(stop,), daemon=True) for _ in range(3)]
    for h in hogs:
        h.start()
    try:
        (busy,) = run_benchmark(cfg, tmp_path / "busy", progress=False)["episodes"]
    finally:
        stop.set()
        for h in hogs:
            h.join(10)
    assert busy["planning_wall_clock_nets"] == 0 == idle["planning_wall_clock_nets"]
    assert _outcome(busy) == _outcome(idle)
    assert busy["plans"] > 0 and len(busy["planning_times_s"]) == len(idle["planning_times_s"])
