"""The power drill in the draw: the oracle on tables drawn from the default objects and the drill.

Usage::

    python -m studies.drill --ycb-dir ../shared/ycb [--suite test] [--episodes 120] [--workers 2]

The drill (035_power_drill) lies flat as an L and is held by its handle (its collision boxes and
grasp spot: README, "Grasp spots"). This runs ``fetch-tidy benchmark --agent oracle`` with
``--object-names`` the eight default objects plus the drill (4-8 objects per table, drawn with
repeats), resuming finished episodes from ``--work``, and reports the drill's placement rate
(bar: >= 90 %) beside the whole run's, each with its count and 95 % interval. A ``test`` run is
logged in TEST_SUITE_LOG.md and written to RESULTS.md with its records in
``benchmarks/results/drill/``; a ``dev`` run (for looking at failures) only prints.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import shlex
import subprocess
import sys
from pathlib import Path

from benchmarks.common import OUTPUT, STUDIES_MD, commit, key_versions, machine, mark, replace_section
from benchmarks.held_out import copy_results, log_run, rate
from fetch_tidy.envs.config import DEFAULT_OBJECTS

DRILL = "035_power_drill"
BAR = 0.9


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--suite", choices=("dev", "test"), default="test")
    p.add_argument("--episodes", type=int, default=120)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--work", type=Path, default=Path("out/drill"))
    args = p.parse_args()
    out = args.work / args.suite
    names = ",".join((*DEFAULT_OBJECTS, DRILL))
    cmd = [sys.executable, "-m", "fetch_tidy.cli", "benchmark", "--agent", "oracle", "--suite", args.suite]
    cmd += ["--episodes", str(args.episodes), "--objects", "4-8", "--object-set", "ycb", "--object-names", names]
    cmd += ["--workers", str(args.workers), "--out", str(out)] + (["--ycb-dir", args.ycb_dir] if args.ycb_dir else [])
    subprocess.run(cmd, check=True)
    results = json.loads((out / "results.json").read_text())
    results["command"] = shlex.join(["python", *cmd[1:]])
    s, v = results["summary"], results["versions"]
    drill = s["placement_by_class"][DRILL]
    others = [r for k, r in s["placement_by_class"].items() if k != DRILL]
    rest = {"successes": sum(r["successes"] for r in others), "n": sum(r["n"] for r in others)}
    with_drill = [e for e in results["episodes"] if DRILL in e["objects"]]
    tables = {"successes": sum(bool(e["success"]) for e in with_drill), "n": len(with_drill)}
    when = dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M")
    rev = commit()
    info = machine()
    lines = [
        "## The power drill in the draw (035_power_drill, held by its handle)",
        "",
        f"Command: `python -m studies.drill {shlex.join(sys.argv[1:])}` (the oracle on the `{args.suite}` suite, "
        "YCB, 4-8 objects drawn with repeats from the eight default objects and the drill, physical grasping)  ",
        f"Commit {rev}, {when} UTC. Machine: {info['cpu']}, {info['cores']} cores. "
        + key_versions(v)
        + ". Rates with their counts and 95 % Wilson intervals.",
        "",
        "| measure | value | target |",
        "|---|---|---|",
        f"| drill placement | {rate(drill)} {mark(drill['rate'] >= BAR)} | >= 90 % |",
        f"| placement of the other objects | {rate(rest)} | |",
        f"| arrangement success, tables with a drill | {rate(tables)} | |",
        f"| arrangement success, all tables | {rate(s['rates']['arrangement_success'])} | |",
        f"| object placement, all | {rate(s['rates']['object_placement'])} | |",
        "| failure causes | "
        + (", ".join(f"{c} {n}" for c, n in s.get("failure_causes", {}).items()) or "none")
        + " | |",
    ]
    body = "\n".join(lines)
    print(body)
    if args.suite == "test":
        log_run(results, when, rev)
        copy_results(out, OUTPUT / "drill")
        replace_section(STUDIES_MD, "drill", body)


if __name__ == "__main__":
    main()
