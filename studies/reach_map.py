"""Map where the Fetch can take an object from above: top-down IK over a grid of table points.

Usage:
    python -m studies.reach_map [--height 0.05] [--step 0.05] [--out benchmarks/results]

Writes ``OUT/reach_map.png`` (green: IK converged, red: not; the table's reachable
band drawn over it) and ``OUT/reach_map.json``; the band of ``fetch_tidy.scene.table.Table``
is chosen from this map.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

from benchmarks.common import STUDIES_MD, machine, replace_section, write_json
from fetch_tidy.atomic import atomic_path
from fetch_tidy.motion.ik import ArmIK
from fetch_tidy.scene.table import Table

SEEDS = (
    np.array([0.2, 0.0, 0.6, 0.0, 1.5, 0.0, 1.0, 0.0]),
    np.array([0.35, 0.0, 0.3, 0.0, 1.2, 0.0, 1.4, 0.0]),
    np.array([0.05, 0.3, 0.9, 0.0, 1.8, 0.0, 0.5, 0.0]),
    np.array([0.05, -0.3, 0.9, 0.0, 1.8, 0.0, 0.5, 0.0]),
)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--height", type=float, default=0.05, help="grip point above the table top, metres")
    p.add_argument("--step", type=float, default=0.025)
    p.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    args = p.parse_args()
    table = Table()
    ik = ArmIK()
    xs = np.arange(table.center[0] - table.half_size[0], table.center[0] + table.half_size[0] + 1e-9, args.step)
    ys = np.arange(table.center[1] - table.half_size[1], table.center[1] + table.half_size[1] + 1e-9, args.step)
    ok = np.zeros((len(ys), len(xs)), bool)
    z = table.height + args.height
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            ok[j, i] = any(ik.solve([x, y, z], seed=s).converged for s in SEEDS)
    scale = 400
    img = np.full(
        (int(2 * table.half_size[1] * scale) + 20, int(2 * table.half_size[0] * scale) + 20, 3), 255, np.uint8
    )

    def px(x: float, y: float) -> tuple[int, int]:
        return (int((x - xs[0]) * scale) + 10, int((ys[-1] - y) * scale) + 10)

    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            cv2.circle(img, px(x, y), 4, (60, 170, 60) if ok[j, i] else (60, 60, 200), -1)
            if table.reachable(x, y):
                cv2.circle(img, px(x, y), 7, (0, 0, 0), 1)
    with atomic_path(args.out / "reach_map.png") as tmp:
        cv2.imwrite(str(tmp), img)
    inside = [(x, y) for y in ys for x in xs if table.reachable(x, y)]
    covered = sum(ok[list(ys).index(y), list(xs).index(x)] for x, y in inside)
    write_json(
        args.out / "reach_map.json",
        {
            "command": "python " + " ".join(sys.argv),
            "machine": machine(),
            "grip_height_above_table_m": args.height,
            "points_in_band": len(inside),
            "band_points_reached": int(covered),
            "x": xs.tolist(),
            "y": ys.tolist(),
            "reached": ok.tolist(),
        },
    )
    body = (
        "## Reach of top-down grasps\n\n"
        f"Command: `python {' '.join(sys.argv)}`\n\n"
        f"Grip point {args.height * 100:.0f} cm above the table top, grid step {args.step * 100:.1f} cm: "
        f"top-down IK (mink, 4 seeds) converged at {covered} of the {len(inside)} grid points of the table's "
        f"reachable band (where messy scenes and tidy layouts put objects) and at {int(ok.sum())} of "
        f"{ok.size} points over the whole table. Map: `benchmarks/results/reach_map.png` (green reached, "
        "red not, circled: the band)."
    )
    replace_section(STUDIES_MD, "reach", body)
    print(f"{covered}/{len(inside)} grid points of the reachable band solved; wrote {args.out / 'reach_map.png'}")


if __name__ == "__main__":
    main()
