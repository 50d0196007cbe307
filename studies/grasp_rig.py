"""How much belief error does a grasp survive? One object alone on dev tables, grasped by the oracle
(or the imagined-goal agent) with its believed pose shifted on purpose.

Usage: ``python -m studies.grasp_rig --ycb-dir ../shared/ycb --object 008_pudding_box
[--tables 10] [--along 0,4,8,12] [--across 0,4] [--turn 0,4,8] [--persist] [--agent imagined]
[--tag NAME] [--workers 2]``;
the table goes into RESULTS.md (one section per object and tag) and the records into
``benchmarks/results/grasp_rig/OBJECT/``.

The oracle knows every object's true pose; here the pose its first grasp is planned from is
moved by ``along`` millimetres along the object's long side, ``across`` millimetres along its
short side and turned by ``turn`` degrees (in the object's own frame), as a camera's error would
move it. Later tries of the move see the truth again; with ``--agent imagined``, they plan from
what the agent's camera sees after the failed try (how well it finds an object its miss pushed).
Each setting is played on the same
``--tables`` dev tables (the object alone, at the table's drawn pose), and the table reports
how often the first try held the object through the lift, and how often the move ended placed,
each with its count and a 95 % interval. Only dev seeds are used: this rig chooses grasp settings.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
from tqdm import tqdm

from benchmarks.common import OUTPUT, STUDIES_MD, commit, replace_section
from fetch_tidy.agents.skills import move_poses
from fetch_tidy.atomic import read_json, write_json
from fetch_tidy.geometry import quat_yaw, yaw_quat
from fetch_tidy.harness.benchmark import BenchmarkConfig, run_one
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.stats import Rate
from fetch_tidy.versions import describe, versions

#: The unpatched method (a worker plays many jobs: each wraps this one, never the last job's wrapper).
_CANDIDATE = move_poses.MovePoses.candidate


def _shifted_candidate(error: tuple[float, float, float], persist: bool) -> Any:
    """``MovePoses.candidate`` planning its first call (every call with ``persist``) from a pose
    moved by ``error`` (along, across, turn)."""
    original = _CANDIDATE
    calls = {"n": 0}

    def candidate(self: Any, slot: int, name: str, pose: np.ndarray, target: Any) -> Any:
        calls["n"] += 1
        if calls["n"] > 1 and not persist:
            return original(self, slot, name, pose, target)
        hx, hy = object_info(name).half_extents
        along, across, turn = error
        yaw = quat_yaw(pose[3:])
        # The long side's direction in the object's frame: x where hx >= hy, else y.
        axis = yaw if hx >= hy else yaw + math.pi / 2
        c, s = math.cos(axis), math.sin(axis)
        moved = pose.copy()
        moved[0] += c * along - s * across
        moved[1] += s * along + c * across
        moved[3:] = yaw_quat(yaw + turn)
        return original(self, slot, name, moved, target)

    return candidate


def play(job: tuple[str, str | None, int, tuple[float, float, float], bool, str]) -> dict[str, Any]:
    name, ycb_dir, index, error, persist, agent = job
    move_poses.MovePoses.candidate = _shifted_candidate(error, persist)  # type: ignore[method-assign]
    cfg = BenchmarkConfig(
        agent=agent,
        suite="dev",
        episodes=index + 1,
        objects=(1, 1),
        object_set="ycb",
        ycb_dir=ycb_dir,
        object_names=(name,),
    )
    record = run_one(cfg, index, None).to_json()
    moves = record.get("move_log") or [{}]
    tries = moves[0].get("tries") or [{}]
    first = tries[0]
    return {
        "error": error,
        "index": index,
        "first_outcome": first.get("outcome", "none"),
        "first_reason": first.get("reason", moves[0].get("reason", "")),
        "width_m": first.get("width_m"),
        "tries": len(tries),
        "widths_m": sorted({t["width_m"] for t in tries if "width_m" in t}),
        "hands_deg": [round(t["hand_yaw_deg"], 1) for t in tries if "hand_yaw_deg" in t],
        "placed": bool(moves[0].get("placed", False)),
        "moves": len(moves),
        "success": bool(record["success"]),
    }


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",") if v.strip()]


def _turned(rows: list[dict[str, Any]]) -> str:
    """How many moves were retried, and in how many a retry turned the hand half a turn (runs
    stored before the hands were recorded: '-')."""
    if any("hands_deg" not in r for r in rows):
        return "-"
    retried = [r["hands_deg"] for r in rows if len(r["hands_deg"]) > 1]
    turned = sum(any(abs((b - a + 180) % 360 - 180) > 150 for a, b in itertools.pairwise(h)) for h in retried)
    return f"{len(retried)} / {turned}"


def report(run: dict[str, Any]) -> str:
    """The RESULTS.md section of one rig run: one row per belief error."""
    name, rows, persist = run["object"], run["rows"], run.get("persist", False)
    agent = run.get("agent", "oracle")
    errors = sorted({tuple(r["error"]) for r in rows})
    which = "Every try" if persist else "The first try"
    later = "; later tries plan from what its camera sees" if agent != "oracle" and not persist else ""
    lines = [
        f"## Grasp rig: {name} alone, its believed pose moved on purpose"
        + (" for every try" if persist else "")
        + ("" if agent == "oracle" else f", {agent} agent")
        + (f" (at {run['commit']})" if "commit" in run else ""),
        "",
        f"Command: `{run['command']}`  ",
        f"{run['tables']} dev tables per setting; commit {run.get('commit', 'not recorded')}; "
        f"{describe(run['packages'])}.",
        "",
        f"{which} of the {agent} agent's first move is planned from a pose moved along the object's long side,",
        f"along its short side and turned{later}; how often the first try held, how often the first move",
        "ended placed, and how often the table ended tidy (later moves included).",
        "",
        "| along mm | across mm | turn deg | first try held | move placed | table tidy | first-try failures "
        "| moves retried / with the hand turned |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for e in errors:
        mine = [r for r in rows if tuple(r["error"]) == e]
        held = Rate(sum(r["first_outcome"] == "placed" for r in mine), len(mine))
        placed = Rate(sum(r["placed"] for r in mine), len(mine))
        tidy = Rate(sum(r["success"] for r in mine), len(mine))
        why = Counter(r["first_reason"] for r in mine if r["first_outcome"] != "placed")
        lines.append(
            f"| {e[0] * 1000:.0f} | {e[1] * 1000:.0f} | {math.degrees(e[2]):.0f} | {held} | {placed} | {tidy} | "
            + (", ".join(f"{k} {v}" for k, v in why.items()) or "-")
            + f" | {_turned(mine)} |"
        )
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--object", required=True, help="a YCB class name, e.g. 008_pudding_box")
    p.add_argument("--tables", type=int, default=10)
    p.add_argument("--along", default="0,4,8,12", help="shifts along the long side, mm")
    p.add_argument("--across", default="0,4", help="shifts along the short side, mm")
    p.add_argument("--turn", default="0,4,8", help="turns, degrees")
    p.add_argument("--persist", action="store_true", help="every try planned from the moved pose, not the first only")
    p.add_argument("--agent", choices=("oracle", "imagined"), default="oracle", help="who grasps")
    p.add_argument("--tag", default="", help="names this run's store and RESULTS section beside others of the object")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--report", action="store_true", help="only rewrite the RESULTS.md section from the stored run")
    args = p.parse_args()
    object_info(args.object)  # a clear error for an unknown class
    suffix = f"-{args.tag}" if args.tag else ""
    store = OUTPUT / "grasp_rig" / args.object / f"rig{suffix}.json"
    if args.report:
        run = read_json(store)
    else:
        errors = [
            (a / 1000, c / 1000, math.radians(t))
            for a, c, t in itertools.product(_floats(args.along), _floats(args.across), _floats(args.turn))
        ]
        jobs = [(args.object, args.ycb_dir, i, e, args.persist, args.agent) for e in errors for i in range(args.tables)]
        with ProcessPoolExecutor(args.workers) as pool:
            rows = list(tqdm(pool.map(play, jobs), total=len(jobs), desc=f"grasp rig {args.object}"))
        command = "python -m studies.grasp_rig " + " ".join(sys.argv[1:])
        run = {
            "object": args.object,
            "command": command,
            "tables": args.tables,
            "persist": args.persist,
            "agent": args.agent,
            "commit": commit(),
            "rows": rows,
            "packages": versions(),
        }
        write_json(store, run)
    body = report(run)
    print(body)
    replace_section(STUDIES_MD, f"grasp-rig-{args.object}{suffix}", body)


if __name__ == "__main__":
    main()
