"""The README's main job on many seeds: does ``fetch-tidy demo`` end tidy on each of seeds 0-19?

Usage: ``python -m studies.demo_seeds [--seeds 20] [--workers 2] [--ycb-dir DIR]``.

Each seed runs ``fetch-tidy demo --seed S --no-video`` as a user would (the imagined-goal agent,
the rule imaginer, 4-8 objects; without ``--ycb-dir`` the objects a fresh install gets: the
compact copy shipped in the package), in its own process. A finished seed's result is kept in
``--work`` with the commit it ran, and not run again at that commit (a result of another commit,
or of a tree with local changes, is run again). The table (every seed's objects, placed count and verdict) goes
into RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from tqdm import tqdm

from benchmarks.common import STUDIES_MD, commit, machine, mark, replace_section
from fetch_tidy import atomic
from fetch_tidy.stats import Rate
from fetch_tidy.versions import describe, versions

RUNNER = """
import json, sys
from fetch_tidy.harness.demo import run_demo
seed, ycb_dir = int(sys.argv[1]), sys.argv[2] or None
r = run_demo(seed, None, None, {"object_set": "ycb", "ycb_dir": ycb_dir}, None)
print("RESULT " + json.dumps({"seed": seed, "objects": r.objects, "success": r.success, "tidy": r.tidy,
      "placed": r.placed, "wall_s": round(r.wall_s, 1), "object_set": r.object_set}))
"""


def one(seed: int, ycb_dir: str | None, work: Path, rev: str) -> dict:
    """Run (or read back, if it ran at commit ``rev``) the demo of one seed, in a fresh process."""
    path = work / f"seed{seed:03d}.json"
    if path.exists() and "local changes" not in rev:
        kept: dict = atomic.read_json(path)
        if kept.get("commit") == rev:
            return kept
    env = dict(os.environ)
    if ycb_dir is None:
        env.pop("FETCH_TIDY_YCB_DIR", None)
    proc = subprocess.run(
        [sys.executable, "-c", RUNNER, str(seed), ycb_dir or ""], capture_output=True, text=True, env=env, check=False
    )
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"the demo of seed {seed} failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}")
    result: dict = json.loads(lines[-1][len("RESULT ") :])
    result["commit"] = rev
    atomic.write_text(path, json.dumps(result) + "\n")
    return result


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20, help="seeds 0 to N-1")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--work", type=Path, default=Path("out/demo_seeds"))
    args = p.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    rev = commit()
    with ThreadPoolExecutor(args.workers) as pool:
        jobs = [pool.submit(one, s, args.ycb_dir, args.work, rev) for s in range(args.seeds)]
        results = [j.result() for j in tqdm(jobs, desc="demo seeds")]
    tidy = Rate(sum(r["success"] for r in results), len(results))
    info = machine()
    lines = [
        "## The demo on seeds 0-19 (`fetch-tidy demo --seed S`)",
        "",
        f"Command: `python -m studies.demo_seeds {shlex.join(sys.argv[1:])}`  ",
        f"Commit {rev}. Machine: {info['cpu']}, {info['cores']} cores. {describe(versions())}. "
        f"Objects: {re.sub(r', /[^)]*', '', results[0]['object_set']) if results else '-'}.",  # no local paths
        "",
        f"Ended tidy (the judge's verdict): **{tidy}** {mark(tidy.successes == tidy.n)} (bar: every seed)",
        "",
        "| seed | objects | placed | verdict | wall time |",
        "|---|---|---|---|---|",
    ]
    for r in results:
        names = ", ".join(n.split("_", 1)[1] for n in r["objects"])
        verdict = "tidy" if r["success"] else "NOT tidy"
        lines.append(f"| {r['seed']} | {names} | {r['placed']}/{len(r['objects'])} | {verdict} | {r['wall_s']:.0f} s |")
    body = "\n".join(lines)
    replace_section(STUDIES_MD, "demo-seeds", body)
    print(body)


if __name__ == "__main__":
    main()
