"""Held-out execution: the agents on the ``test`` suite, under the locked and the newest allowed versions.

Usage::

    python -m benchmarks.held_out --ycb-dir ../shared/ycb --python .venv/bin/python \\
        [--python /path/to/newest/bin/python] [--agents oracle,imagined] [--imaginer rule|ours]
        [--style rows|columns|in_place] [--estimator geometric|dope] [--episodes 200] [--workers 2]

Each ``--python`` is the interpreter of an environment with fetch-tidy installed (the quick
start's ``.venv`` installs ``constraints.txt``; one made with ``FETCH_TIDY_CONSTRAINTS=`` gets
the newest releases ``pyproject.toml`` allows). For each environment and agent it runs
``fetch-tidy benchmark --suite test`` (resuming finished episodes from ``--work``), reads the
versions from the run's own ``results.json``, copies its results into
``benchmarks/results/held_out/AGENT_mujocoVERSION/``, writes the table into RESULTS.md and appends the
run to ``benchmarks/TEST_SUITE_LOG.md``: the test suite is for reporting only, and every run of
it is logged. Without ``--python`` it only rewrites the table from the runs already stored.
``--imaginer`` (the imagined agent's goal imaginer), ``--estimator`` (how it reads its targets off
the imagined goal; ``dope``: the thesis's full path, the DOPE-style network on the imagined RGB) and
``--style`` (the tidy style asked for) are passed through; a run's folder and row name them, and
the imagined agent's gap is taken to the oracle of the same versions and style.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import shlex
import shutil
import subprocess
from pathlib import Path
from typing import Any

from benchmarks.common import OUTPUT, RESULTS_MD, commit, key_versions, machine, mark, replace_section
from fetch_tidy import atomic
from fetch_tidy.stats import Rate

HERE = Path(__file__).resolve().parent
STORE = OUTPUT / "held_out"
BARS = {"oracle_success": 0.98, "oracle_ci_low": 0.95, "placement": 0.995, "imagined_gap": 0.03, "plan_p95_s": 0.3}


def run(python: str, agent: str, args: argparse.Namespace, out: Path) -> dict[str, Any]:
    """Run (or resume) one agent on the test suite in the environment of ``python``; its results."""
    cmd = [python, "-m", "fetch_tidy.cli", "benchmark", "--agent", agent, "--suite", "test"]
    cmd += ["--episodes", str(args.episodes), "--objects", "4-8", "--object-set", "ycb", "--workers", str(args.workers)]
    cmd += ["--style", args.style]
    cmd += ["--imaginer", args.imaginer, "--estimator", args.estimator] if agent == "imagined" else []
    cmd += ["--out", str(out)] + (["--ycb-dir", args.ycb_dir] if args.ycb_dir else [])
    subprocess.run(cmd, check=True)
    results: dict[str, Any] = json.loads((out / "results.json").read_text())
    results["command"] = shlex.join(cmd)
    return results


def rate(r: dict[str, Any]) -> str:
    """A stored rate (``summary.rates.*``) as text, with its count and 95 % interval."""
    return Rate(r["successes"], r["n"]).format(1)


def log_run(results: dict[str, Any], when: str, rev: str) -> None:
    """Append one run to TEST_SUITE_LOG.md."""
    s = results["summary"]["rates"]
    v = results["versions"]
    line = (
        f"| {when} | {rev} | `{results['command']}` | success {rate(s['arrangement_success'])}, "
        f"placement {rate(s['object_placement'])}"
        + (f", tidy near where it stood {rate(s['tidy_near'])}" if "tidy_near" in s else "")
        + f"; mujoco {v.get('mujoco')} |"
    )
    log = HERE / "TEST_SUITE_LOG.md"
    atomic.write_text(log, log.read_text().rstrip("\n") + "\n" + line + "\n")


def copy_results(work: Path, dest: Path) -> None:
    """Copy a benchmark run's results and plots (not its episode records) into ``dest``."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in ("results.json", "results.md", "success_vs_objects.png", "time_breakdown.png"):
        shutil.copy(work / name, dest / name)


def label(agent: str, imaginer: str, style: str, estimator: str = "geometric") -> str:
    """A run's name: the agent (with its imaginer, for the imagined agent, and its estimator past the
    geometric one) and, past rows, the style."""
    name = agent if agent != "imagined" or imaginer == "rule" else f"{agent}:{imaginer}"
    name = name if agent != "imagined" or estimator == "geometric" else f"{name}+{estimator}"
    return name if style == "rows" else f"{name}, {style}"


def store(agent: str, args: argparse.Namespace, results: dict[str, Any], work: Path, when: str, rev: str) -> None:
    """Copy a run's results into ``benchmarks/results/held_out/NAME_mujocoV/`` with when, where and how it ran."""
    imaginer = args.imaginer if agent == "imagined" else "none"
    estimator = args.estimator if agent == "imagined" else "none"
    name = label(agent, imaginer, args.style, estimator).replace(":", "_").replace(", ", "_").replace("+", "_")
    dest = STORE / f"{name}_mujoco{results['versions'].get('mujoco')}"
    copy_results(work, dest)
    run_info = {"agent": agent, "imaginer": imaginer, "estimator": estimator, "style": args.style}
    cpu = machine()
    run_info |= {"when_utc": when, "commit": rev, "machine": f"{cpu['cpu']}, {cpu['cores']} cores"}
    run_info["command"] = results["command"]
    atomic.write_text(dest / "run.json", json.dumps(run_info, indent=1) + "\n")


def table(args_line: str) -> str:
    """The RESULTS.md section, from every run stored in ``benchmarks/results/held_out``: oracle rows first."""
    runs = []
    for folder in sorted(STORE.glob("*_mujoco*")):
        info = json.loads((folder / "run.json").read_text())
        runs.append((info["agent"] != "oracle", folder.name, info, json.loads((folder / "results.json").read_text())))
    runs.sort(key=lambda r: r[:2])
    ran_on = sorted({r[2]["machine"] for r in runs if "machine" in r[2]})
    unknown = sum("machine" not in r[2] for r in runs)
    lines = [
        "## Held-out execution (the `test` suite: YCB, 4-8 objects, physical grasping)",
        "",
        f"Command: `python -m benchmarks.held_out {args_line}`, one run per agent and environment; each row "
        "gives the commit it ran (stored with its records in `benchmarks/results/held_out/`).  ",
        f"Machines: {'; '.join(ran_on) or 'none recorded'}"
        + (f" ({unknown} earlier runs did not record theirs: 2-core machines). " if unknown else ". ")
        + "Rates with their counts and 95 % Wilson intervals. Every run is in `benchmarks/TEST_SUITE_LOG.md`.",
        "",
        "| agent (imaginer, style) | commit | versions | episodes | arrangement success (>= 98 %, low end >= 95 %) "
        "| object placement (>= 99.5 %) | pick success | planning p95 (<= 300 ms) | tidy near where it stood "
        "| failure causes |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    lines += _rows(runs)
    lines += [
        "",
        "*Tidy near where it stood* is the carry judge (`fetch_tidy.judges.carry`), for a style whose layout reads the "
        "scene: tidy, each class in one line, carried at most a little farther than the canonical layout; for such "
        "a style it is the arrangement success the bar reads (the canonical layout is one rule's choice among "
        "layouts that carry about as far, and flips when positions are off by millimetres). Runs recorded before "
        "it was kept, and the styles it does not judge, show n/a.",
    ]
    return "\n".join(lines)


def _rows(runs: list[tuple[bool, str, dict[str, Any], dict[str, Any]]]) -> list[str]:
    """One table row per stored run, oracle runs first (an imagined row reads its gap to the oracle
    run of the same MuJoCo release and style)."""
    lines: list[str] = []
    oracle: dict[tuple[str, str], float] = {}
    oracle_near: dict[tuple[str, str], float] = {}
    for _, _, run_info, results in runs:
        agent = run_info["agent"]
        style = run_info.get("style", "rows")  # runs stored before styles were passed through ran rows
        s, v = results["summary"], results["versions"]
        key = (v.get("mujoco", ""), style)
        versions = key_versions(v)
        succ = s["rates"]["arrangement_success"]
        ok = ""
        if agent == "oracle":
            oracle[key] = succ["rate"]
            if s["rates"].get("tidy_near") is not None:
                oracle_near[key] = s["rates"]["tidy_near"]["rate"]
            ok = mark(succ["rate"] >= BARS["oracle_success"] and succ["ci95"][0] >= BARS["oracle_ci_low"])
        elif key in oracle:
            gap = oracle[key] - succ["rate"]
            ok = f"{mark(gap <= BARS['imagined_gap'])} ({-gap * 100:+.1f} points from the oracle)"
        place = s["rates"]["object_placement"]
        p95 = s["planning_time_p95_s"]
        causes = ", ".join(f"{c} {n}" for c, n in s.get("failure_causes", {}).items()) or "none"
        carried = near(s, None if agent == "oracle" else oracle_near.get(key))
        lines.append(
            f"| {label(agent, run_info.get('imaginer', 'rule'), style, run_info.get('estimator', 'geometric'))} "
            f"| {run_info['commit']} | {versions} "
            f"| {s['episodes']} | {rate(succ)} {ok} "
            f"| {rate(place)} {mark(place['rate'] >= BARS['placement'])} | {rate(s['rates']['pick_success'])} "
            f"| {p95 * 1e3:.0f} ms {mark(p95 <= BARS['plan_p95_s'])} | {carried} | {causes} |"
        )
    return lines


def near(summary: dict[str, Any], oracle: float | None = None) -> str:
    """The carry judge's rate of a run, n/a where its records hold none; with the ``oracle``'s rate
    of its style, whether it is within the bar of it."""
    r = summary["rates"].get("tidy_near")
    if r is None:
        return "n/a"
    if oracle is None:
        return rate(r)
    gap = oracle - r["rate"]
    return f"{rate(r)} {mark(gap <= BARS['imagined_gap'])} ({-gap * 100:+.1f} points from the oracle)"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--python", action="append", default=[], help="interpreter of an environment (repeat)")
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--agents", default="oracle,imagined")
    p.add_argument("--imaginer", default="ours", help="the imagined agent's goal imaginer (default ours)")
    p.add_argument("--style", default="rows", help="tidy style asked for (default rows)")
    p.add_argument("--estimator", default="geometric", help="the imagined agent's target reader (default geometric)")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--work", type=Path, default=Path("out/held_out"))
    args = p.parse_args()
    when = dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M")
    rev = commit()
    for k, python in enumerate(args.python):
        for agent in args.agents.split(","):
            reader = "" if args.estimator == "geometric" else f"_{args.estimator}"
            work = args.work / f"env{k}_{agent}_{args.imaginer}{reader}_{args.style}"
            results = run(python, agent, args, work)
            log_run(results, when, rev)
            store(agent, args, results, work, when, rev)
    body = table(
        "--ycb-dir ../shared/ycb --python ENV/bin/python --agents AGENT [--imaginer I] [--estimator E] [--style S] "
        "--episodes 200 --workers 2"
    )
    replace_section(RESULTS_MD, "held_out", body)
    print(body)


if __name__ == "__main__":
    main()
