"""What ``evaluate imagine`` writes for people: the markdown table of its results and the figures
(the thesis's figures 18 and 19: tidy RGB and tidy masks of every method beside the ground truth)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from fetch_tidy.atomic import write_image, write_text
from fetch_tidy.data.sheet import colorize


def _fmt(v: Any, pct: bool = False) -> str:
    if v is None:
        return "-"
    return f"{100 * v:.1f} %" if pct else f"{v:.3f}" if abs(v) < 10 else f"{v:.1f}"


def results_table(results: Mapping[str, Any]) -> str:
    """Markdown tables of a results dict: all sets, then each set (its style, multisets and object counts)."""
    head = (
        "| method | seg mIoU | tidy mIoU | count consistency | (components) | goal tidy (rule-free) "
        "| goal at the canonical poses | centroid error (px) | PSNR (dB) | SSIM | latency (ms) |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n"
    )

    def rows(summary: Mapping[str, Any]) -> str:
        return "".join(
            f"| {m} | {_fmt(s['seg_miou'])} | {_fmt(s['tidy_miou'])} | {_fmt(s['count_consistency'], True)} | "
            f"{_fmt(s.get('count_consistency_components'), True)} | {_fmt(s.get('goal_tidy'), True)} | "
            f"{_fmt(s.get('goal_at_canonical'), True)} | {_fmt(s['centroid_error_px'])} | {_fmt(s['psnr'])} | "
            f"{_fmt(s['ssim'])} | {_fmt(s.get('latency_ms'))} |\n"
            for m, s in summary.items()
        )

    n = next(iter(results["summary"].values()))["scenes"]
    what = "test" if results["settings"]["split"] == "test" else "validation"
    text = f"All {what} scenes ({n}):\n\n" + head + rows(results["summary"])
    for name, part in results["by_set"].items():
        k = next(iter(part["summary"].values()))["scenes"]
        about = f"style {part['style']}, multisets {part['multisets']}, {part['objects']} objects"
        text += f"\nSet `{name}` ({about}; {k} scenes):\n\n" + head + rows(part["summary"])
    return text


def _label(img: npt.NDArray[np.uint8], text: str) -> npt.NDArray[np.uint8]:
    pad = np.full((14, img.shape[1], 3), 255, np.uint8)
    cv2.putText(pad, text, (2, 11), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (0, 0, 0), 1, cv2.LINE_AA)
    return np.concatenate([pad, img], 0)


def _grid(rows: list[list[npt.NDArray[np.uint8]]], labels: list[str]) -> npt.NDArray[np.uint8]:
    lines = [
        np.concatenate([_label(c, labels[j]) if i == 0 else c for j, c in enumerate(r)], 1) for i, r in enumerate(rows)
    ]
    return np.concatenate(lines, 0)


def figures_png(figures: list[dict[str, Any]], outdir: Path, segments: Callable[[str], bool]) -> None:
    """``fig18_rgb.png`` (every method's tidy RGB) and ``fig19_masks.png`` (the tidy masks of the
    methods that ``segments``), a row per scene of ``figures``, and ``figures.txt`` saying which."""
    rgb_rows, mask_rows = [], []
    rgb_methods = [m for m in figures[0]["goals"] if m != "ground_truth"]  # in the order they were evaluated
    mask_methods = [m for m in rgb_methods if segments(m)]
    for f in figures:
        gt, goals = f["gt"], f["goals"]
        for i in range(f["k"]):
            rgb_rows.append([gt["messy_rgb"][i], *[goals[m].tidy_rgb[i] for m in rgb_methods], gt["tidy_rgb"][i]])
            mask_rows.append(
                [
                    colorize(gt["messy_semantic"][i]),
                    *[colorize(goals[m].tidy_mask[i]) for m in mask_methods],
                    colorize(gt["tidy_semantic"][i]),
                ]
            )
    styles = ", ".join(f["style"] for f in figures)
    for name, rows, cols in (
        ("fig18_rgb.png", rgb_rows, ["input", *rgb_methods, "ground truth"]),
        ("fig19_masks.png", mask_rows, ["input mask", *mask_methods, "ground truth"]),
    ):
        grid = _grid(rows, cols)
        scale = 2 if grid.shape[1] < 800 else 1  # small images (tests): enlarge so they can be looked at
        big = cv2.resize(grid, (grid.shape[1] * scale, grid.shape[0] * scale), interpolation=cv2.INTER_NEAREST)
        write_image(outdir / name, big)
    write_text(outdir / "figures.txt", f"rows: {figures[0]['k']} test scenes per style ({styles}), in that order\n")
