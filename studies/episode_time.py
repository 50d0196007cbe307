"""Wall time of a 6-object oracle episode, one episode at a time (the machine otherwise idle).

Usage: ``python -m studies.episode_time --ycb-dir ../shared/ycb [--episodes 20]``.

On one core: ``taskset -c 0 python -m studies.episode_time ...`` (the table says how many
cores the run could use). Runs ``--episodes`` oracle episodes of the ``dev`` suite with
exactly six YCB objects, one worker, and writes the median and 90th-percentile wall time, the
simulated time per wall second and where the wall time went into RESULTS.md. Run it on an idle
machine: it measures time, which depends on load (the outcomes do not).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

from benchmarks.common import STUDIES_MD, machine, mark, measure_section, replace_section
from fetch_tidy.harness.benchmark import BenchmarkConfig, run_benchmark

BAR_S = 20.0
BAR_RATIO = 20.0  # simulated seconds per wall second


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--work", type=Path, default=Path("out/episode_time"))
    args = p.parse_args()
    cfg = BenchmarkConfig(
        agent="oracle", suite="dev", episodes=args.episodes, objects=(6, 6), object_set="ycb", ycb_dir=args.ycb_dir
    )
    results = run_benchmark(cfg, args.work)
    eps = results["episodes"]
    wall = np.array([e["episode_wall_time_s"] for e in eps])
    sim = np.array([e["sim_time_s"] for e in eps])
    step = np.array([e["step_wall_time_s"] for e in eps])
    plan = np.array([e["planning_wall_time_s"] for e in eps])
    info = machine()
    s = results["summary"]["rates"]["arrangement_success"]
    med = float(np.median(wall))
    machine_line = (
        f"Machine: {info['cpu']}, {info['cores']} cores ({len(os.sched_getaffinity(0))} usable by this run), "
        f"one episode at a time; mujoco "
        f"{info['packages'].get('mujoco')}. {len(eps)} episodes of the `dev` suite with six YCB objects "
        f"(success {s['successes']}/{s['n']})."
    )
    shares = f"{np.sum(step) / np.sum(wall):.0%} / {np.sum(plan) / np.sum(wall):.0%}"
    rows = [
        ("episode wall time, median", f"{med:.1f} s {mark(med <= BAR_S)}", f"<= {BAR_S:.0f} s"),
        ("episode wall time, 90th percentile", f"{np.percentile(wall, 90):.1f} s", ""),
        ("simulated time, median", f"{np.median(sim):.1f} s", ""),
        (
            "simulated seconds per wall second, median",
            f"{np.median(sim / wall):.1f} {mark(np.median(sim / wall) >= BAR_RATIO)}",
            f">= {BAR_RATIO:.0f}",
        ),
        ("share of wall time in env steps (physics, control) / planning", shares, ""),
    ]
    command = f"python -m studies.episode_time {' '.join(sys.argv[1:])}"
    body = measure_section("A 6-object oracle episode, one at a time", command, machine_line, rows)
    replace_section(STUDIES_MD, "episode_time", body)
    print(body)


if __name__ == "__main__":
    main()
