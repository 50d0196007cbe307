"""The closed-loop benchmark: the imagined-goal agent beside the oracle agent on the same seeds.

Usage: ``python -m benchmarks.closed_loop --ycb-dir ../shared/ycb [--episodes 50] [--variant-episodes 20]``.
Runs ``fetch-tidy benchmark`` for the oracle and for each imagined-goal variant (resuming finished
episodes from ``--work``), copies each run's results.json, results.md and plots into
``benchmarks/results/closed_loop/VARIANT/`` and writes the table into RESULTS.md. The main agent
(rule imaginer, geometric estimator, depth) runs on ``--episodes`` seeds, the other variants on
the first ``--variant-episodes`` of them.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path
from typing import Any

from benchmarks.common import RESULTS_MD, machine, mark, replace_section
from fetch_tidy.harness.benchmark import BenchmarkConfig, run_benchmark

BARS = {"success": 0.80, "gap": 0.10, "target_m": 0.02, "wall_s": 90.0}

#: name -> (agent settings, main run?, most episodes of a variant run (None: --variant-episodes))
VARIANTS: dict[str, tuple[dict[str, Any], bool, int | None]] = {
    "oracle": ({"agent": "oracle"}, True, None),
    "rule": ({"agent": "imagined", "imaginer": "rule"}, True, None),
    "rule_rgb_only": ({"agent": "imagined", "imaginer": "rule", "depth": False}, False, None),
    "rule_dope": ({"agent": "imagined", "imaginer": "rule", "estimator": "dope"}, False, None),
    "rule_simulator_initial": ({"agent": "imagined", "imaginer": "rule", "initial_poses": "simulator"}, False, None),
    "ours": ({"agent": "imagined", "imaginer": "ours"}, False, None),
    # Their imagined goals hold almost none of the table's objects (see the perception table): fewer seeds.
    "pix2pix": ({"agent": "imagined", "imaginer": "pix2pix"}, False, 10),
    "cyclegan": ({"agent": "imagined", "imaginer": "cyclegan"}, False, 10),
}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--episodes", type=int, default=50)
    p.add_argument("--variant-episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--variants", default=",".join(VARIANTS))
    p.add_argument("--work", type=Path, default=Path("out/closed_loop"))
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/closed_loop"))
    args = p.parse_args()
    runs: dict[str, dict[str, Any]] = {}
    for name in args.variants.split(","):
        if name not in VARIANTS:
            raise SystemExit(f"unknown variant {name!r}; allowed: {', '.join(VARIANTS)}")
        settings, main_run, cap = VARIANTS[name]
        cfg = BenchmarkConfig.of(
            episodes=args.episodes if main_run else min(args.episodes, cap or args.variant_episodes),
            seed=args.seed,
            objects=(4, 8),
            object_set="ycb",
            ycb_dir=args.ycb_dir,
            grasp="physical",
            workers=args.workers,
            **settings,
        )
        work = args.work / name
        results = run_benchmark(cfg, work)
        dest = args.out / name
        dest.mkdir(parents=True, exist_ok=True)
        for f in ("results.json", "results.md", "success_vs_objects.png", "time_breakdown.png"):
            shutil.copy(work / f, dest / f)
        runs[name] = results
    body = _table(runs, "python " + " ".join(sys.argv), args.workers)
    replace_section(RESULTS_MD, "closed-loop", body)
    print(body)


def _oracle_on(runs: dict[str, dict[str, Any]], episodes: list[dict[str, Any]]) -> float | None:
    """The oracle's success rate on the seeds of ``episodes``."""
    if "oracle" not in runs:
        return None
    by_seed = {e["seed"]: e["success"] for e in runs["oracle"]["episodes"]}
    flags = [by_seed[e["seed"]] for e in episodes if e["seed"] in by_seed]
    return sum(flags) / len(flags) if flags else None


def _table(runs: dict[str, dict[str, Any]], command: str, workers: int) -> str:
    info = machine()
    lines = [
        "## Closed loop: tidying toward an imagined goal (YCB, 4-8 objects, physical grasping)",
        "",
        f"Command: `{command}`  ",
        f"Machine: {info['cpu']}, {info['cores']} cores; `--workers {workers}` (wall times are per episode, "
        "two episodes at a time). Per-run tables, plots and per-episode records (each failure with its "
        "cause): `benchmarks/results/closed_loop/VARIANT/`.",
        "",
        "Arrangement success is the env's canonical goal (the same judge as the oracle's); tidy is the "
        "rule-free judge (grouped, squared, in lines, upright, not overlapping). Bars apply to the "
        "main agent (`rule`, on every seed).",
        "",
        "| agent | episodes | arrangement success (>= 80 %) | oracle, same seeds (gap <= 10 pts) | tidy "
        "| perception counts right | goal count-consistent | target error, median (<= 2 cm) "
        "| episode wall, median / max (<= 90 s) | failure causes |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in runs.items():
        s, eps = r["summary"], r["episodes"]
        main_run = VARIANTS[name][1] and name != "oracle"
        oracle = _oracle_on(runs, eps)
        succ = s["arrangement_success_rate"]
        ok = f" {mark(succ >= BARS['success'])}" if main_run else ""
        gap = "" if oracle is None or name == "oracle" else f"{oracle:.0%}"
        if main_run and oracle is not None:
            gap += f" {mark(oracle - succ <= BARS['gap'])}"
        walls = [e["episode_wall_time_s"] for e in eps]
        wall = f"{s['episode_wall_time_median_s']:.0f} / {max(walls):.0f} s"
        if main_run:
            wall += f" {mark(max(walls) <= BARS['wall_s'])}"
        if "perception_count_rate" in s:
            tgt = s["target_position_error_median_m"]
            staged = f"{s['perception_count_rate']:.0%} | {s['goal_count_consistency']:.0%} | {tgt * 100:.2f} cm" + (
                f" {mark(tgt <= BARS['target_m'])}" if main_run else ""
            )
        else:
            staged = "- | - | -"
        causes = ", ".join(f"{k} {v}" for k, v in sorted(s["failure_causes"].items())) or "none"
        label = r["settings"]["agent"] if name == "oracle" else f"imagined: {name}"
        lines.append(
            f"| {label} | {s['episodes']} | {succ:.0%}{ok} | {gap} | {s['tidy_rate']:.0%} | {staged} | {wall} "
            f"| {causes} |"
        )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
