"""Episodes on Ray: the same results as the local backend, and the throughput of two Ray workers
against one, measured in one run on this machine.

Usage::

    python -m benchmarks.scale_out --ycb-dir ../shared/ycb [--episodes 8]

Runs the oracle on the first ``--episodes`` seeds of the dev suite three times: on the local
backend (2 worker processes), on a local Ray instance of 1 CPU and on one of 2 CPUs. Checks that
the three give identical episode records (timings aside) and writes the throughputs (episodes per
hour of the run, from the first task to the last result; the cluster's start is reported apart)
and their ratio into ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from importlib import metadata
from pathlib import Path
from typing import Any

from benchmarks.common import OUTPUT, RESULTS_MD, machine, mark, measure_section, replace_section, write_json
from fetch_tidy.harness.benchmark import BenchmarkConfig, run_benchmark
from fetch_tidy.harness.records import TIMING_FIELDS
from fetch_tidy.versions import describe

BAR = 1.8


def _outcomes(results: dict[str, Any]) -> list[dict[str, Any]]:
    return [{k: v for k, v in e.items() if k not in TIMING_FIELDS} for e in results["episodes"]]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--ycb-dir", type=Path, default=None)
    p.add_argument("--episodes", type=int, default=8)
    p.add_argument("--out", type=Path, default=None, help="run folders (default: a temporary folder)")
    args = p.parse_args()
    base = BenchmarkConfig(
        agent="oracle",
        episodes=args.episodes,
        suite="dev",
        object_set="ycb",
        ycb_dir=None if args.ycb_dir is None else str(args.ycb_dir),
    )
    runs = {
        "local, 2 workers": {"backend": "local", "workers": 2},
        "ray, 1 CPU": {"backend": "ray", "workers": 1},
        "ray, 2 CPUs": {"backend": "ray", "workers": 2},
    }
    root = args.out or Path(tempfile.mkdtemp(prefix="scale_out_"))
    results = {}
    for i, (name, how) in enumerate(runs.items()):
        cfg = BenchmarkConfig(**{**base.__dict__, **how})
        results[name] = run_benchmark(cfg, root / f"run{i}")
        if results[name]["run"]["episodes_run"] != args.episodes:
            raise SystemExit(f"{root / f'run{i}'} held finished episodes; give an empty --out")
    reference = _outcomes(results["local, 2 workers"])
    same = all(_outcomes(r) == reference for r in results.values())
    rate = {n: args.episodes / r["run"]["wall_time_s"] * 3600 for n, r in results.items()}
    ratio = rate["ray, 2 CPUs"] / rate["ray, 1 CPU"]
    info = machine()
    command = "python -m benchmarks.scale_out " + " ".join(sys.argv[1:])
    success = results["local, 2 workers"]["summary"]["rates"]["arrangement_success"]
    rows = [
        (
            "episode records, ray vs local (timings aside)",
            f"{'identical' if same else 'DIFFERENT'} {mark(same)}",
            "identical",
        ),
        *[
            (
                f"throughput, {n}",
                f"{rate[n]:.0f} episodes/h ({r['run']['wall_time_s']:.0f} s; start {r['run']['startup_s']:.0f} s)",
                "",
            )
            for n, r in results.items()
        ],
        ("throughput, 2 Ray workers / 1", f"{ratio:.2f}x {mark(ratio >= BAR)}", f">= {BAR}x"),
        ("arrangement success (each run)", f"{success['successes']}/{success['n']}", "same in every run"),
    ]
    body = measure_section(
        f"Scale-out on Ray (oracle, YCB, 4-8 objects, dev seeds 0-{args.episodes - 1})",
        command,
        f"Machine: {info['cpu']}, {info['cores']} cores; {describe(results['ray, 2 CPUs']['versions'])}; "
        f"ray {metadata.version('ray')}.",
        rows,
    )
    write_json(OUTPUT / "scale_out.json", {"rows": rows, "command": command, **info})
    replace_section(RESULTS_MD, "scale-out", body)
    print(body)
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
