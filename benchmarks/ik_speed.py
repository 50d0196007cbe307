"""IK speed: wall time of mink top-down solves for grasp poses over the table's reachable band.

Usage: ``python -m benchmarks.ik_speed [--n 300]``. Targets are grip-site points 5 to
25 cm above the table at random reachable spots with random gripper yaw, solved from
the ready seed (as the agents' first seed). Reports the time per converged solve.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.common import RESULTS_MD, machine, measure_section, replace_section, write_json
from fetch_tidy.motion.grasps import hand_quat
from fetch_tidy.motion.ik import (
    READY_SEED,
    ArmIK,
)
from fetch_tidy.scene.table import Table

TARGET_MS = 1.0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=300)
    p.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    args = p.parse_args()
    rng = np.random.default_rng(0)
    table = Table()
    ik = ArmIK()
    targets = []
    while len(targets) < args.n:
        x = rng.uniform(*table.x_range)
        y = rng.uniform(-table.work_half_width, table.work_half_width)
        if table.reachable(x, y):
            targets.append((np.array([x, y, table.height + rng.uniform(0.05, 0.25)]), rng.uniform(-math.pi, math.pi)))
    times, iters, ok = [], [], 0
    for pos, yaw in targets:
        quat = hand_quat(yaw)
        t0 = time.perf_counter()
        r = ik.solve(pos, quat, READY_SEED)
        dt = time.perf_counter() - t0
        if r.converged:
            ok += 1
            times.append(dt)
            iters.append(r.iterations)
    t = np.array(times) * 1e3
    res = {
        "targets": args.n,
        "converged": ok,
        "converged_ms_median": float(np.median(t)),
        "converged_ms_mean": float(t.mean()),
        "converged_ms_p95": float(np.percentile(t, 95)),
        "iterations_median": float(np.median(iters)),
    }
    command = "python " + " ".join(sys.argv)
    info = machine()
    write_json(args.out / "ik_speed.json", {"command": command, "machine": info, "results": res})
    mark = "✓" if res["converged_ms_median"] <= TARGET_MS else "✗"
    body = measure_section(
        "IK speed (mink + daqp, torso + arm, top-down grasp poses)",
        command,
        f"Machine: {info['cpu']}, {info['cores']} cores",
        [
            ("converged solves", f"{ok} of {args.n}", ""),
            (
                "wall time per converged solve, median (ms)",
                f"{res['converged_ms_median']:.2f} {mark}",
                f"<= {TARGET_MS}",
            ),
            ("mean / p95 (ms)", f"{res['converged_ms_mean']:.2f} / {res['converged_ms_p95']:.2f}", ""),
            ("iterations, median", f"{res['iterations_median']:.0f}", ""),
        ],
    )
    replace_section(RESULTS_MD, "ik-speed", body)
    print(body)


if __name__ == "__main__":
    main()
