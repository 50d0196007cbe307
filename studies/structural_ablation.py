"""The structural loss ablated over training seeds: arrangers trained with and without it, same data, steps, seeds.

Usage::

    python -m studies.structural_ablation --data data/train_rows data/train_columns --ycb-dir ../shared/ycb \\
        [--seeds 0,1,2] [--steps 1000] [--limit 200] [--work out/structural_ablation]

For each seed and each variant (``ours``: the arrangement objective with its structural loss,
thesis eq. 10; ``no_latent``: the same with ``lambda_latent`` 0) this runs, through the command
line a user has,

1. ``fetch-tidy train arrange --packing --data DATA --steps N --seed S [--no-latent] --out WORK/VARIANT_sS``,
   which resumes a run that stopped (its checkpoint);
2. ``fetch-tidy export`` of that run as ``arrange.pt`` into a weights folder beside a copy of the
   shipped segmenter, instance stage and texture network, so that only the arranger differs;
3. ``fetch-tidy evaluate imagine --imaginers ours --weights THAT --data DATA --limit L`` on the
   validation split of each ``--data`` set (pairs 8 and 9 of every ten; never a test set).

A finished step is not run again: rerunning the same command goes on where it stopped. It writes
every run's numbers, and over the seeds their mean and sample standard deviation, into
``benchmarks/results/structural_ablation.json`` and a ``RESULTS.md`` section. A claim that the
structural loss helps needs the two variants apart by more than their spread over seeds.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

from benchmarks.common import OUTPUT, STUDIES_MD, key_versions, machine, replace_section, write_json
from fetch_tidy.imagine.weights import SHIPPED

OUT = OUTPUT / "structural_ablation.json"
VARIANTS = {"ours": [], "no_latent": ["--no-latent"]}
#: The shipped files every run's weights folder shares: only the arranger is trained here.
SHARED = ("segment.pt", "instances.pt", "texture.pt")
MEASURES = ("count_consistency", "tidy_miou", "centroid_error_px")


def cli(*args: str) -> None:
    """Run ``fetch-tidy ARGS`` in this interpreter's environment; a failure stops the benchmark."""
    subprocess.run([sys.executable, "-m", "fetch_tidy.cli", *args], check=True)


def one_run(variant: str, seed: int, args: argparse.Namespace) -> dict[str, Any]:
    """Train (or resume), export and evaluate one variant and seed; its summary on the val splits."""
    run = args.work / f"{variant}_s{seed}"
    data = [str(d) for d in args.data]
    cli(
        "train",
        "arrange",
        "--packing",
        "--data",
        *data,
        "--steps",
        str(args.steps),
        "--seed",
        str(seed),
        *VARIANTS[variant],
        "--out",
        str(run),
    )
    weights = run / "weights"
    weights.mkdir(exist_ok=True)
    for name in SHARED:
        if not (weights / name).exists():
            shutil.copy(SHIPPED / name, weights / name)
    cli("export", str(run), "--out", str(weights / "arrange.pt"))
    evaluation = run / "val"
    if not (evaluation / "results.json").exists():
        extra = ["--ycb-dir", str(args.ycb_dir)] if args.ycb_dir else []
        cli(
            "evaluate",
            "imagine",
            "--imaginers",
            "ours",
            "--weights",
            str(weights),
            "--data",
            *data,
            "--limit",
            str(args.limit),
            "--latency-images",
            "1",
            "--out",
            str(evaluation),
            *extra,
        )
    summary: dict[str, Any] = json.loads((evaluation / "results.json").read_text())["summary"]["ours"]
    return {k: summary[k] for k in (*MEASURES, "scenes")}


def spread(values: list[float]) -> tuple[float, float]:
    """Mean and sample standard deviation (0 for one value)."""
    return statistics.fmean(values), statistics.stdev(values) if len(values) > 1 else 0.0


def section(runs: dict[str, dict[int, dict[str, Any]]], command: str, info: dict[str, Any], budget: str) -> str:
    """The RESULTS.md section: each variant's mean ± spread over seeds, and each seed's count consistency."""
    rows = []
    for variant, by_seed in runs.items():
        cells = []
        for k in MEASURES:
            mean, sd = spread([r[k] for r in by_seed.values()])
            cells.append(f"{100 * mean:.1f} ± {100 * sd:.1f}" if k == "count_consistency" else f"{mean:.3f} ± {sd:.3f}")
        each = ", ".join(f"seed {s}: {100 * r['count_consistency']:.1f} %" for s, r in by_seed.items())
        rows.append(f"| {variant} | {' | '.join(cells)} | {each} |")
    pkg = info["packages"]
    seeds = sorted({s for by_seed in runs.values() for s in by_seed})
    return "\n".join(
        [
            "## The structural loss over training seeds (validation split)",
            "",
            f"Command: `{command}`  ",
            f"Versions: {key_versions(pkg)}. Every run: {budget}.",
            "",
            "Mean ± sample standard deviation over seeds " + ", ".join(map(str, seeds)) + ":",
            "",
            "| variant | count consistency (%) | tidy mIoU | centroid error (px) | count consistency per seed |",
            "|---|---|---|---|---|",
            *rows,
        ]
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, nargs="+", required=True, help="training sets; their val splits are measured")
    p.add_argument("--seeds", default="0,1,2", help="training seeds, comma-separated (default 0,1,2)")
    p.add_argument("--steps", type=int, default=1000, help="training steps of every run (default 1000)")
    p.add_argument("--limit", type=int, default=200, help="val pairs per set (default 200)")
    p.add_argument("--ycb-dir", type=Path, default=None)
    p.add_argument("--work", type=Path, default=Path("out/structural_ablation"))
    args = p.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    if len(seeds) < 3:
        raise SystemExit(f"--seeds {args.seeds}: an ablation claim needs at least three training seeds")
    # Seed-major, so that a benchmark stopped part-way has both variants of the seeds it finished.
    runs: dict[str, dict[int, dict[str, Any]]] = {v: {} for v in VARIANTS}
    for seed in seeds:
        for variant in VARIANTS:
            runs[variant][seed] = one_run(variant, seed, args)
    command = "python " + " ".join(sys.argv)
    info = machine()
    write_json(OUT, {"command": command, "machine": info, "steps": args.steps, "runs": runs})
    body = section(runs, command, info, f"{args.steps} steps from scratch, {args.limit} val pairs per set")
    replace_section(STUDIES_MD, "structural_ablation", body)
    print(body)


if __name__ == "__main__":
    main()
