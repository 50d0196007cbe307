"""Version drift: the same oracle benchmark under the tested versions and under the newest allowed ones.

Usage::

    python -m studies.version_drift --ycb-dir ../shared/ycb --python .venv/bin/python \\
        --python /tmp/newest/bin/python [--episodes 10] [--seed 0] [--workers 2]

Each ``--python`` is the interpreter of an environment with fetch-tidy installed (the
quick start's ``.venv`` installs ``constraints.txt``; another made with
``FETCH_TIDY_CONSTRAINTS=`` gets the newest releases ``pyproject.toml`` allows). Each runs
``fetch-tidy benchmark`` on the same seeds (resuming from ``--work``); the versions come
from each run's own ``results.json``. The table, with a 95 % Wilson interval per rate and
the failed seeds, goes into RESULTS.md: a drift the constraints file hides from users
shows here.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from benchmarks.common import machine, replace_section
from fetch_tidy.stats import wilson

KEYS = ("mujoco", "mujoco-core", "torch", "ompl", "mink", "numpy")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--python", action="append", required=True, help="interpreter of an environment (repeat)")
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--work", type=Path, default=Path("out/version_drift"))
    p.add_argument("--results", type=Path, default=Path("benchmarks/RESULTS.md"))
    args = p.parse_args()
    rows = []
    for k, python in enumerate(args.python):
        out = args.work / f"env{k}"
        cmd = [python, "-m", "fetch_tidy.cli", "benchmark", "--agent", "oracle", "--episodes", str(args.episodes)]
        cmd += ["--seed", str(args.seed), "--objects", "4-8", "--workers", str(args.workers), "--out", str(out)]
        cmd += ["--object-set", "ycb"] + (["--ycb-dir", args.ycb_dir] if args.ycb_dir else [])
        subprocess.run(cmd, check=True)
        results = json.loads((out / "results.json").read_text())
        eps = results["episodes"]
        ok = sum(e["success"] for e in eps)
        lo, hi = wilson(ok, len(eps))
        failed = [f"{e['seed']} ({e['failure_cause']})" for e in eps if not e["success"]]
        versions = results.get("versions", {})
        rows.append((versions, ok, len(eps), lo, hi, failed))
    info = machine()
    first = args.seed * 1000
    lines = [
        "## Version drift (oracle, YCB, 4-8 objects, physical grasping)",
        "",
        f"Command: `python {' '.join(sys.argv)}`  ",
        f"Machine: {info['cpu']}, {info['cores']} cores. Seeds {first}-{first + args.episodes - 1} "
        "(development seeds, the ones the motion stack was tuned on: a drift check, not a headline).",
        "The first environment is the quick start's (`constraints.txt`); an environment of the newest allowed "
        "releases is made with `python3 -m venv /tmp/newest && /tmp/newest/bin/pip install torch==2.13.0 && "
        "/tmp/newest/bin/pip install -e .` (no constraints).",
        "",
        "| " + " | ".join(KEYS) + " | tidied | 95 % interval | failed seeds (cause) |",
        "|" + "---|" * (len(KEYS) + 3),
    ]
    for versions, ok, n, lo, hi, failed in rows:
        cells = [versions.get(key, "?") for key in KEYS]
        lines.append(f"| {' | '.join(cells)} | {ok} of {n} | {lo:.0%}-{hi:.0%} | {', '.join(failed) or 'none'} |")
    replace_section(args.results, "version_drift", "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
