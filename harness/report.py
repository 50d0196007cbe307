"""Benchmark reports: a Markdown table and PNG plots of a results.json."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from fetch_tidy.atomic import atomic_path, write_text
from fetch_tidy.judges.arrangement import POSITION_TOL
from fetch_tidy.judges.carry import CARRY_SLACK
from fetch_tidy.stats import Rate
from fetch_tidy.versions import describe


def _ran_on(run: dict[str, Any]) -> str:
    """Where the last run's episodes ran, e.g. ``Ran on: ray (2 nodes, 32 CPUs), 10 episodes in 412 s.``"""
    where = f"{run['backend']} ({run['nodes']} node{'s' if run['nodes'] != 1 else ''}, {run['cpus']:g} CPUs"
    where += f", {run['workers']} workers)" if "workers" in run else ")"
    return f"Ran on: {where}, {run['episodes_run']} episodes in {run['wall_time_s']:.0f} s."


def markdown_table(results: dict[str, Any]) -> str:
    """Per-object-count rows and a total row of the main metrics."""
    s = results["summary"]
    cfg = results["settings"]
    lines = [
        f"Agent `{cfg['agent']}`{_variant(cfg)}, object set `{cfg['object_set']}`, grasp `{cfg['grasp']}`, planner "
        f"`{cfg['planner']}`, {s['episodes']} episodes ({_seeds(cfg)}), "
        f"{cfg['objects'][0]}-{cfg['objects'][1]} objects.",
        "",
        f"Versions: {describe(results['versions'])}." if "versions" in results else "Versions: not recorded.",
        *(["", _ran_on(results["run"])] if "run" in results else []),
        "",
        "| objects | episodes | arrangement success | object placement | episode wall time (median) |",
        "|---|---|---|---|---|",
    ]
    for n, row in s["by_object_count"].items():
        won = round(row["arrangement_success_rate"] * row["episodes"])
        lines.append(
            f"| {n} | {row['episodes']} | {Rate(won, row['episodes'])} | {row['object_placement_rate']:.1%} "
            f"| {row['episode_wall_time_median_s']:.1f} s |"
        )
    rates = _rates(s)
    lines.append(
        f"| **all** | {s['episodes']} | **{rates['arrangement_success']}** | **{rates['object_placement'].format(1)}** "
        f"| {s['episode_wall_time_median_s']:.1f} s |"
    )
    yaw = "n/a" if s["yaw_error_median_deg"] is None else f"{s['yaw_error_median_deg']:.1f} deg"
    lines += [
        "",
        f"- pick success (moves the robot started that ended with the object released at its target): "
        f"{s['pick_success_rate']:.1%}; grasp attempts {s['grasp_attempts']}, retries {s['grasp_retries']}; "
        f"moves deferred because no grasp or place pose was free {s.get('moves_deferred', 0)}",
        f"- planning: {s['planning_queries']} queries, {s['planning_success_rate']:.1%} solved, "
        f"median {s['planning_time_median_s'] * 1e3:.1f} ms, p95 {s['planning_time_p95_s'] * 1e3:.1f} ms",
        f"- median errors: position {s['position_error_median_m'] * 100:.2f} cm, yaw {yaw}",
        f"- median simulated time per episode {s['sim_time_median_s']:.0f} s; "
        f"truncated episodes {s['truncated_episodes']}",
        f"- rule-free tidiness judge (grouped, squared, in lines, upright, not overlapping): "
        f"{rates['tidy'] if 'tidy' in rates else 'n/a'} of episodes tidy",
        *_near_lines(rates),
        "- failure causes: " + (", ".join(f"{k} {v}" for k, v in s.get("failure_causes", {}).items()) or "none"),
        *_stage_lines(s),
        "- placement rate by object: " + ", ".join(_by_class(s)),
    ]
    return "\n".join(lines) + "\n"


def _near_lines(rates: dict[str, Rate]) -> list[str]:
    """The carry judge's line, for a style whose layout reads the scene."""
    if "tidy_near" not in rates:
        return []
    return [
        f"- carry judge (tidy, each class in one line, carried at most {100 * CARRY_SLACK:.0f} % farther than the "
        f"canonical layout and {100 * POSITION_TOL:.0f} cm per object): {rates['tidy_near']} of episodes tidy near "
        "where the objects stood"
    ]


def _by_class(s: dict[str, Any]) -> list[str]:
    """Each object's placement rate, with its count where the summary has it (older files do not)."""
    counted = s.get("placement_by_class", {})
    return [
        f"{k.split('_', 1)[1]} " + (str(Rate(counted[k]["successes"], counted[k]["n"])) if k in counted else f"{v:.0%}")
        for k, v in s["placement_rate_by_class"].items()
    ]


def _rates(s: dict[str, Any]) -> dict[str, Rate]:
    """The summary's rates with their counts (older results files have only the rates: counts from them)."""
    if "rates" in s:
        return {k: Rate(v["successes"], v["n"]) for k, v in s["rates"].items()}
    n, objects = s["episodes"], s["objects"]
    return {
        "arrangement_success": Rate(round(s["arrangement_success_rate"] * n), n),
        "object_placement": Rate(round(s["object_placement_rate"] * objects), objects),
    }


def _seeds(cfg: dict[str, Any]) -> str:
    if cfg.get("suite"):
        return f"`{cfg['suite']}` suite, seed {cfg['seed']}"
    return f"seed {cfg['seed']}"


def _variant(cfg: dict[str, Any]) -> str:
    if cfg["agent"] != "imagined":
        return ""
    depth = "depth" if cfg.get("depth", True) else "RGB only"
    return (
        f" (imaginer `{cfg.get('imaginer')}`, estimator `{cfg.get('estimator')}` with {depth}, "
        f"initial poses {cfg.get('initial_poses')})"
    )


def _turn_text(s: dict[str, Any]) -> str:
    if "initial_yaw_error_median_deg" not in s:  # a summary of records older than the heading errors
        return ""
    return (
        f", heading error median {s['initial_yaw_error_median_deg']:.1f} deg, "
        f"p99 {s['initial_yaw_error_p99_deg']:.1f} deg"
    )


def _stage_lines(s: dict[str, Any]) -> list[str]:
    if "perception_count_rate" not in s:
        return []
    return [
        f"- perception of the messy table: counts right in {s['perception_count_rate']:.0%} of episodes, "
        f"median initial position error {s['initial_position_error_median_m'] * 100:.2f} cm" + _turn_text(s),
        f"- imagined goal count-consistent in {s['goal_count_consistency']:.0%} of episodes; target poses vs the "
        f"canonical goal: median {s['target_position_error_median_m'] * 100:.2f} cm, "
        f"p90 {s['target_position_error_p90_m'] * 100:.2f} cm; "
        f"imagination median {s['imagination_time_median_s']:.2f} s",
    ]


def plot(results: dict[str, Any], out: Path) -> list[Path]:
    """``success_vs_objects.png`` and ``time_breakdown.png`` in ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s, eps = results["summary"], results["episodes"]
    counts = [int(n) for n in s["by_object_count"]]
    rows = list(s["by_object_count"].values())
    paths = []
    fig, ax = plt.subplots(figsize=(6, 4))
    x = np.arange(len(counts))
    ax.bar(x - 0.2, [r["arrangement_success_rate"] for r in rows], 0.4, label="arrangement success")
    ax.bar(x + 0.2, [r["object_placement_rate"] for r in rows], 0.4, label="object placement")
    ax.set_xticks(x, [str(c) for c in counts])
    ax.set_xlabel("objects on the table")
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("rate")
    ax.set_title(
        f"{results['settings']['agent']} / {results['settings']['object_set']} / {results['settings']['grasp']}"
    )
    ax.legend(loc="lower left")
    fig.tight_layout()
    paths.append(out / "success_vs_objects.png")
    with atomic_path(paths[-1]) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4))
    # Everything else: IK and checks, ordering, and for a perceiving agent its looks and imagination.
    other = "other (IK, looking, imagining, ordering)"
    parts: dict[str, list[float]] = {"planning": [], "physics + control": [], other: []}
    for n in counts:
        sel = [e for e in eps if e["n_objects"] == n]
        plan = float(np.mean([e["planning_wall_time_s"] for e in sel]))
        step = float(np.mean([e["step_wall_time_s"] for e in sel]))
        wall = float(np.mean([e["episode_wall_time_s"] for e in sel]))
        parts["planning"].append(plan)
        parts["physics + control"].append(step)
        parts[other].append(max(0.0, wall - plan - step))
    bottom = np.zeros(len(counts))
    for label, vals in parts.items():
        ax.bar([str(c) for c in counts], vals, bottom=bottom, label=label)
        bottom += np.array(vals)
    ax.set_xlabel("objects on the table")
    ax.set_ylabel("mean wall seconds per episode")
    ax.set_title("where an episode's wall time goes")
    ax.legend()
    fig.tight_layout()
    paths.append(out / "time_breakdown.png")
    with atomic_path(paths[-1]) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return paths


def write_report(results: dict[str, Any], out: Path) -> None:
    """Write ``results.md`` and the plots next to ``results.json``."""
    write_text(out / "results.md", markdown_table(results))
    plot(results, out)
