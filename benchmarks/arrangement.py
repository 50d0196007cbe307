"""The arrangement benchmark suite: the oracle agent on both object sets, physical and attach grasping.

Usage: ``python -m benchmarks.arrangement --ycb-dir ../shared/ycb [--episodes 50] [--workers 2]``.
Runs ``fetch-tidy benchmark`` for each combination (resuming finished episodes from
``--work``), copies each run's results.json, results.md and plots into
``benchmarks/results/arrangement/SET_GRASP/`` and writes the table into RESULTS.md.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path
from typing import Any

from benchmarks.common import RESULTS_MD, machine, mark, replace_section
from fetch_tidy.harness.benchmark import BenchmarkConfig, run_benchmark

BARS = {"success": 0.90, "placement": 0.98, "plan_median_ms": 30.0, "plan_p95_ms": 300.0, "wall_6_s": 60.0}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--sets", default="ycb,proxy")
    p.add_argument("--grasps", default="physical,attach")
    p.add_argument("--work", type=Path, default=Path("out/arrangement"))
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/arrangement"))
    args = p.parse_args()
    rows = []
    for object_set in args.sets.split(","):
        for grasp in args.grasps.split(","):
            cfg = BenchmarkConfig(
                episodes=args.episodes,
                seed=args.seed,
                objects=(4, 8),
                object_set=object_set,
                ycb_dir=args.ycb_dir if object_set != "proxy" else None,
                grasp=grasp,
                workers=args.workers,
            )
            work = args.work / f"{object_set}_{grasp}"
            results = run_benchmark(cfg, work)
            dest = args.out / f"{object_set}_{grasp}"
            dest.mkdir(parents=True, exist_ok=True)
            for name in ("results.json", "results.md", "success_vs_objects.png", "time_breakdown.png"):
                shutil.copy(work / name, dest / name)
            rows.append((object_set, grasp, results["summary"]))
    body = _section(rows, args.workers)
    replace_section(RESULTS_MD, "arrangement", body)
    print(body)


def _section(rows: list[tuple[str, str, dict[str, Any]]], workers: int) -> str:
    """The "arrangement" section of RESULTS.md: one row per set and grasp, then the weakest classes."""
    info = machine()
    command = "python " + " ".join(sys.argv)
    lines = [
        "## Arrangement benchmark (oracle goals, 4-8 objects)",
        "",
        f"Command: `{command}`  ",
        f"Machine: {info['cpu']}, {info['cores']} cores; `--workers {workers}`. Per-run tables, plots and "
        "per-episode records: `benchmarks/results/arrangement/SET_GRASP/`.",
        "",
        "Bars apply to physical grasping; attach (a weld while held, as in the thesis) is shown for comparison.",
        "",
        "| set | grasp | episodes | arrangement success (>= 90 %) | object placement (>= 98 %) | pick success "
        "| planning median (<= 30 ms) | planning p95 (<= 300 ms) | 6-object episode wall time, median (<= 60 s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for object_set, grasp, s in rows:
        six = s["by_object_count"].get("6")
        wall6 = (
            f"{six['episode_wall_time_median_s']:.1f} s {mark(six['episode_wall_time_median_s'] <= BARS['wall_6_s'])}"
            if six
            else "n/a"
        )
        bar = grasp == "physical"
        ok_s = mark(s["arrangement_success_rate"] >= BARS["success"]) if bar else ""
        ok_p = mark(s["object_placement_rate"] >= BARS["placement"]) if bar else ""
        med, p95 = s["planning_time_median_s"] * 1e3, s["planning_time_p95_s"] * 1e3
        lines.append(
            f"| {object_set} | {grasp} | {s['episodes']} "
            f"| {s['arrangement_success_rate']:.0%} {ok_s} | {s['object_placement_rate']:.1%} {ok_p} "
            f"| {s['pick_success_rate']:.1%} "
            f"| {med:.1f} ms {mark(med <= BARS['plan_median_ms'])} | {p95:.0f} ms {mark(p95 <= BARS['plan_p95_ms'])} "
            f"| {wall6} |"
        )
    lines.append("")
    for object_set, grasp, s in rows:
        worst = sorted(s["placement_rate_by_class"].items(), key=lambda kv: kv[1])[:3]
        lines.append(
            f"- {object_set}/{grasp}: lowest placement rates "
            + ", ".join(f"{k.split('_', 1)[1]} {v:.0%}" for k, v in worst)
            + f"; grasp retries {s['grasp_retries']} of {s['grasp_attempts']} attempts"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
