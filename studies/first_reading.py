"""The imagined-goal agent's first reading of the table (classes and counts) against the truth, on ``dev`` tables.

Usage::

    python -m studies.first_reading [--tables 200] [--objects 4-8] [--object-names A,B,...] [--tag NAME]

For each ``dev`` table the agent takes its first look as in an episode (:meth:`ImaginedGoalAgent.aim`:
read the table with depth, no motion) and the classes it read are compared with the objects the
env placed. A table counts when the two multisets are the same; the wrong ones are listed with what
was read too many and too few. Every object stands at an episode's start, so an object the look
reads lying down (:attr:`ObjectEstimate.standing` False) is a misreading too: those tables are
counted and listed apart. Writes ``benchmarks/results/first_reading/TAG.json`` and a RESULTS.md
section per tag. Dev tables only: this chooses perception fixes.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from typing import Any

from tqdm import tqdm

from benchmarks.common import OUTPUT, STUDIES_MD, commit, key_versions, machine, replace_section, write_json
from fetch_tidy.agents.skills.robot import SimRobot
from fetch_tidy.errors import ConfigError
from fetch_tidy.harness.benchmark import BenchmarkConfig, make_agent, make_env
from fetch_tidy.stats import Rate


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tables", type=int, default=200)
    p.add_argument("--objects", default="4-8", help="objects per table, MIN-MAX")
    p.add_argument("--object-names", default=None, help="comma-separated classes to draw from (default: the env's)")
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--tag", default="default", help="names this run's store and RESULTS section")
    args = p.parse_args()
    try:
        lo, hi = (int(v) for v in args.objects.split("-"))
    except ValueError:
        raise SystemExit(f"--objects {args.objects!r}: give MIN-MAX, e.g. 4-8") from None
    names = tuple(args.object_names.split(",")) if args.object_names else None
    try:
        cfg = BenchmarkConfig(
            agent="imagined",
            suite="dev",
            episodes=args.tables,
            objects=(lo, hi),
            ycb_dir=args.ycb_dir,
            object_names=names,
        )
        env = make_env(cfg, render=False)
    except ConfigError as exc:
        raise SystemExit(str(exc)) from None
    wrong, lying = _read_tables(cfg, env, args.tables, args.tag)
    _write(args, wrong, lying)


def _read_tables(cfg: Any, env: Any, tables: int, tag: str) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The tables whose first reading got the classes or counts wrong, and those where it read an
    object lying down."""
    agent = make_agent(cfg, 0)
    wrong: list[dict[str, Any]] = []
    lying: list[dict[str, Any]] = []
    try:
        for i in tqdm(range(tables), desc=f"first reading ({tag})"):
            env.reset(seed=cfg.episode_seed(i))
            eyes, _ = agent.aim(SimRobot(env, None))
            assert agent.last is not None
            truth, read = Counter(env.unwrapped.object_names), Counter(agent.last.names)
            if truth != read:
                wrong.append({"table": i, "too_many": dict(read - truth), "too_few": dict(truth - read)})
            down = [e.name for e in eyes.reader.read(*eyes.look())[1] if not e.standing]
            if down:
                lying.append({"table": i, "lying": down})
    finally:
        agent.close()
        env.close()
    return wrong, lying


def _write(args: argparse.Namespace, wrong: list[dict[str, Any]], lying: list[dict[str, Any]]) -> None:
    """The run's store and its section of the studies' RESULTS.md."""
    rate = Rate(args.tables - len(wrong), args.tables)
    standing = Rate(args.tables - len(lying), args.tables)
    command = "python -m studies.first_reading " + " ".join(sys.argv[1:])
    info = machine()
    write_json(
        OUTPUT / "first_reading" / f"{args.tag}.json",
        {
            "command": command,
            "commit": commit(),
            "machine": info,
            "tables": args.tables,
            "wrong": wrong,
            "lying": lying,
        },
    )
    lines = [
        f"## First reading of the table, dev tables ({args.tag})",
        "",
        f"Command: `{command}` at {commit()}  ",
        f"{key_versions(info['packages'])}.",
        "",
        f"The agent's first look read exactly the table's objects (classes and counts) in {rate}.",
        *([""] if wrong else []),
        *(f"- table {w['table']}: read too many {w['too_many'] or '-'}, too few {w['too_few'] or '-'}" for w in wrong),
        "",
        f"Every object read standing (none lying down) in {standing}.",
        *([""] if lying else []),
        *(f"- table {w['table']}: read lying {', '.join(w['lying'])}" for w in lying),
    ]
    replace_section(STUDIES_MD, f"first-reading-{args.tag}", "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
