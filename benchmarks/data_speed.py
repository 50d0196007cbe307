"""Dataset generation speed: pairs/s with all five views at the training size, through the CLI's code path.

Usage: ``python -m benchmarks.data_speed --ycb-dir ../shared/ycb [--pairs 200] [--workers 2] [--repeats 3]``.
Each repeat generates a fresh dataset (env construction and worker start-up included) and
the table reports the median rate.
"""

from __future__ import annotations

import argparse
import functools
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common import RESULTS_MD, machine, measure_section, replace_section, write_json
from fetch_tidy.data.generate import DEFAULT_VIEWS, TRAINING_SIZE, GenerateConfig, generate
from fetch_tidy.envs import FetchTidyEnv

TARGET = 10.0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--pairs", type=int, default=200)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    args = p.parse_args()
    object_set = "ycb" if args.ycb_dir else "proxy"
    settings = {"object_set": object_set, "ycb_dir": args.ycb_dir, "control": "joint", "arm_start": "tucked"}
    rates = []
    for _ in range(args.repeats):
        root = Path(tempfile.mkdtemp(prefix="fetch-tidy-data-"))
        try:
            cfg = GenerateConfig(pairs=args.pairs, workers=args.workers)
            t0 = time.perf_counter()
            generate(root / "ds", cfg, functools.partial(FetchTidyEnv, **settings), settings, progress=False)
            rates.append(args.pairs / (time.perf_counter() - t0))
        finally:
            shutil.rmtree(root, ignore_errors=True)
    rate = float(np.median(rates))
    command = "python " + " ".join(sys.argv)
    info = machine()
    write_json(args.out / "data_speed.json", {"command": command, "machine": info, "rates": rates, "median": rate})
    mark = "✓" if rate >= TARGET else "✗"
    w, h = TRAINING_SIZE
    body = measure_section(
        "Dataset generation speed",
        command,
        f"Machine: {info['cpu']}, {info['cores']} cores; object set {object_set}, {len(DEFAULT_VIEWS)} views "
        f"({', '.join(DEFAULT_VIEWS)}) at {w}x{h}, RGB + depth + semantic + instance for both scenes of a pair.",
        [
            (
                f"pairs/s, median of {args.repeats} runs of {args.pairs} pairs, {args.workers} workers",
                f"{rate:.1f} {mark}",
                f">= {TARGET:.0f}",
            ),
            ("runs", ", ".join(f"{r:.1f}" for r in rates), ""),
        ],
    )
    replace_section(RESULTS_MD, "data-speed", body)
    print(body)


if __name__ == "__main__":
    main()
