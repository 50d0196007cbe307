"""Goal-imagination quality and speed: every method side by side on validation scenes, against the bars.

Usage::

    python -m benchmarks.imagine --data data/rows data/columns --ycb-dir ../shared/ycb [--cards]

Runs ``fetch-tidy evaluate imagine`` (the same code path) with the shipped weights (or
``--weights DIR``) into ``benchmarks/results/imagine/``, writes the table and the bars into
``RESULTS.md`` and, with ``--cards``, a model card beside each weights file.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from benchmarks.common import RESULTS_MD, machine, mark, replace_section, write_json
from fetch_tidy import atomic
from fetch_tidy.cli import main as cli
from fetch_tidy.data.generate import remake_command
from fetch_tidy.imagine.weights import SHIPPED, load_weights

BARS = {"seg_miou": 0.90, "count_consistency": 0.95, "latency_ms": 100.0}
#: Which evaluated methods each weights file serves, and the measure its card leads with.
CARD_METHODS = {
    "segment.pt": (("ours",), "seg_miou"),
    "instances.pt": (("ground_truth",), "count_consistency"),
    "arrange.pt": (("ours",), "tidy_miou"),
    "arrange_no_latent.pt": (("no_latent",), "tidy_miou"),
    "texture.pt": (("ours", "no_latent"), "psnr"),
    "pix2pix.pt": (("pix2pix",), "psnr"),
    "cyclegan.pt": (("cyclegan",), "psnr"),
}


def bars_table(summary: dict[str, Any]) -> list[str]:
    """The bars of the goal-imagination issue, measured."""
    ours = summary["ours"]
    rows = [
        ("segmentation mIoU", f"{ours['seg_miou']:.3f} {mark(ours['seg_miou'] >= BARS['seg_miou'])}", ">= 0.90"),
        (
            "ours: count consistency",
            f"{100 * ours['count_consistency']:.1f} % {mark(ours['count_consistency'] >= BARS['count_consistency'])}",
            ">= 95 %",
        ),
    ]
    for other in ("pix2pix", "cyclegan", "no_latent"):
        if other in summary:
            o = summary[other]
            better = ours["tidy_miou"] > o["tidy_miou"] and ours["count_consistency"] > o["count_consistency"]
            rows.append(
                (
                    f"ours vs {other}: tidy mIoU, count consistency",
                    f"{ours['tidy_miou']:.3f} vs {o['tidy_miou']:.3f}, {100 * ours['count_consistency']:.1f} vs "
                    f"{100 * o['count_consistency']:.1f} % {mark(better)}",
                    "better on both",
                )
            )
    lat = ours["latency_ms"]
    rows.append(("ours: latency per image, CPU", f"{lat:.0f} ms {mark(lat <= BARS['latency_ms'])}", "<= 100 ms"))
    return ["| measure | value | bar |", "|---|---|---|", *[f"| {a} | {b} | {c} |" for a, b, c in rows]]


def _started_from(src: dict[str, Any]) -> str:
    """The card line of the weights a run started from, and of those they started from, to the first."""
    steps = []
    while src:
        minutes = f", {src['seconds'] / 60:.0f} min" if src.get("seconds") else ""
        note = f": {src['note']}" if src.get("note") else ""
        steps.append(
            f"`{src['file']}` (stage {src['stage']}, {src['steps']} steps{minutes}, on "
            f"{', '.join(src.get('data', []))}){note}"
        )
        src = src.get("started_from") or {}
    return "- **Started from:** " + "; which started from ".join(steps) + "."


def _metric_rows(results: dict[str, Any], methods: tuple[str, ...] | list[str]) -> list[str]:
    """The card's metrics table rows: every method over all sets, then per set."""
    lines = []
    parts = [(p["style"], p["summary"]) for p in results["by_set"].values()]
    for style, summ in [("all", results["summary"]), *parts]:
        for m in methods:
            s = summ[m]
            seg = "-" if s["seg_miou"] is None else f"{s['seg_miou']:.3f}"
            cen = "-" if s["centroid_error_px"] is None else f"{s['centroid_error_px']:.2f}"
            lines.append(
                f"| {m} | {style} | {seg} | {s['tidy_miou']:.3f} | {100 * s['count_consistency']:.1f} % | {cen} | "
                f"{s['psnr']:.2f} | {s['ssim']:.3f} |"
            )
    return lines


def write_card(path: Path, results: dict[str, Any], command: str) -> Path:
    """A model card (markdown) beside the weights file ``path``."""
    _, meta = load_weights(path)
    methods, lead = CARD_METHODS[path.name]
    cfg = meta["config"]
    minutes = f"{meta['seconds'] / 60:.0f} min" if meta.get("seconds") else "not recorded"
    if meta.get("seconds_note"):
        minutes += f" ({meta['seconds_note']})"
    data = " ".join(meta["data"])
    train = f"fetch-tidy train {meta['stage']} --data {data} --out runs/{path.stem} --steps {meta['steps']}"
    if cfg.get("lambda_latent") == 0:
        train += " --no-latent"
    if cfg.get("init_from"):
        train += f" --resume-from {Path(cfg['init_from']).name}  # the weights it started from"
    size = "x".join(map(str, meta.get("size", [])))
    settings = json.dumps({k: v for k, v in cfg.items() if k not in ("steps", "checkpoint_every")})
    lines = [
        f"# `{path.name}`: {meta['stage']} ({meta['kind']})",
        "",
        f"- **Data:** {', '.join(meta['data'])} (training split, pairs 0-7 of every ten), view "
        f"`{meta.get('view')}`, {size} px; the tidy styles it imagines: {', '.join(meta.get('styles', []))}.",
        f"- **Training:** {meta['steps']} steps, batch {cfg['batch']}, lr {cfg['lr']}, seed {cfg['seed']}; "
        f"wall time {minutes} on 2 CPU cores.",
        f"- **Settings:** `{settings}`",
        *([f"- **Note:** {meta['note']}."] if meta.get("note") else []),
        *([_started_from(meta["started_from"])] if meta.get("started_from") else []),
        f"- **Size:** {path.stat().st_size / 1e6:.2f} MB (float16); network `{meta['kind']}` "
        f"`{json.dumps(meta['kwargs'])}`.",
        "",
        "## Metrics (validation split: pairs 8 and 9 of every ten of each train set)",
        "",
        "The numbers on frozen test sets are in `benchmarks/IMAGINE_TEST_LOG.md` (one reading per model).",
        "",
        "| method | style | seg mIoU | tidy mIoU | count consistency | centroid error (px) | PSNR | SSIM |",
        "|---|---|---|---|---|---|---|---|",
    ]
    lines += _metric_rows(results, methods)
    lines += [
        "",
        f"Leading measure for this network: `{lead}`. Measured by `{command}`.",
        "",
        "## Reproduce",
        "",
        "```bash",
        *[remake_command(r) for r in meta["data"]],
        train,
        f"fetch-tidy export runs/{path.stem} --out {path.name}",
        "```",
        "",
    ]
    card = path.with_suffix(".md")
    atomic.write_text(card, "\n".join(lines))
    return card


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", nargs="+", required=True)
    p.add_argument("--weights", type=Path, default=SHIPPED)
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--limit", type=int, default=None)
    p.add_argument("--latency-images", type=int, default=50)
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/imagine"))
    p.add_argument("--cards", action="store_true", help="write a model card beside each weights file")
    p.add_argument("--card-files", default=None, help="with --cards: only these weights files, comma-separated")
    args = p.parse_args()
    argv = ["evaluate", "imagine", "--data", *args.data, "--out", str(args.out), "--weights", str(args.weights)]
    argv += ["--latency-images", str(args.latency_images)]
    if args.ycb_dir:
        argv += ["--ycb-dir", args.ycb_dir]
    if args.limit:
        argv += ["--limit", str(args.limit)]
    if cli(argv) != 0:
        raise SystemExit("evaluation failed")
    results = json.loads((args.out / "results.json").read_text())
    command = "python " + " ".join(sys.argv)
    info = machine()
    write_json(args.out / "machine.json", {"command": command, "machine": info})
    body = "\n".join(
        [
            "## Goal imagination (top camera, 128x96, validation scenes)",
            "",
            f"Command: `{command}`  ",
            f"Machine: {info['cpu']}, {info['cores']} cores, torch {info['packages']['torch']} on CPU. "
            "Figures: `benchmarks/results/imagine/fig18_rgb.png` (input | pix2pix | CycleGAN | no structural loss | "
            "ours | rule-based | ground truth) and `fig19_masks.png` (the tidy masks).",
            "",
            *bars_table(results["summary"]),
            "",
            (args.out / "results.md").read_text(),
        ]
    )
    replace_section(RESULTS_MD, "imagine", body)
    print(body)
    if args.cards:
        # Machine-readable card numbers: the shipped-weights test checks fresh scenes against them.
        write_json(args.weights / "metrics.json", {"command": command, **results["summary"]})
        only = args.card_files.split(",") if args.card_files else list(CARD_METHODS)
        for name in only:
            if (args.weights / name).exists():
                print("wrote", write_card(args.weights / name, results, command))


if __name__ == "__main__":
    main()
