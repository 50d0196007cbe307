"""Side-by-side evaluation of goal imaginers on the held-out test split of one or more datasets.

Per method (see :func:`evaluate`): ``seg_miou`` (segmentation of the messy image; ``None`` for
methods that do not segment it), ``tidy_miou`` (imagined tidy mask vs ground truth),
``count_consistency`` (share of scenes whose imagined tidy mask holds exactly the input's objects
by class and count), ``centroid_error_px`` (mean distance of matched object centroids, imagined
vs ground-truth tidy mask), ``psnr`` and ``ssim`` (tidy RGB vs ground truth) and ``latency_ms``
(median time of one image's imagination, batch 1). The ``ground_truth`` row applies the same
measures to the ground-truth tidy images: the ceiling the counting can reach.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import cv2
import numpy as np
import numpy.typing as npt
import torch
from tqdm import tqdm

from fetch_tidy.atomic import write_image, write_json, write_text
from fetch_tidy.counting import count_objects
from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.data.sheet import colorize
from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.evaluation.metrics import centroid_errors, confusion, miou, psnr, ssim
from fetch_tidy.imagine.imaginer import ImaginedGoal
from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT
from fetch_tidy.versions import versions

#: Methods whose ``semantic_mask`` is not part of how they imagine (the image-to-image baselines).
NO_SEGMENTATION = ("pix2pix", "cyclegan")


class Imaginer(Protocol):
    """What :func:`evaluate` runs: ``imagine(rgb batch, style) -> ImaginedGoal``."""

    def imagine(self, rgb: npt.ArrayLike, style: str | None = None) -> ImaginedGoal: ...


class _Tally:
    def __init__(self, areas: Mapping[int, float]) -> None:
        self.areas = areas
        self.seg = np.zeros((1, 1), np.int64)
        self.tidy = np.zeros((1, 1), np.int64)
        self.consistent: list[bool] = []
        self.centroid: list[float] = []
        self.psnr: list[float] = []
        self.ssim: list[float] = []

    def add(self, goal: ImaginedGoal, gt: Mapping[str, Any]) -> None:
        self.seg = self.seg + confusion(goal.semantic_mask, gt["messy_semantic"])
        self.tidy = self.tidy + confusion(goal.tidy_mask, gt["tidy_semantic"])
        for mask, want, gmask in zip(goal.tidy_mask, gt["counts"], gt["tidy_semantic"], strict=True):
            self.consistent.append(count_objects(mask, self.areas) == want)
            self.centroid += centroid_errors(mask, gmask)
        pred = torch.from_numpy(goal.tidy_rgb).permute(0, 3, 1, 2).float() / 255
        ref = torch.from_numpy(gt["tidy_rgb"]).permute(0, 3, 1, 2).float() / 255
        self.psnr += psnr(pred, ref).tolist()
        self.ssim += ssim(pred, ref).tolist()

    def summary(self, segments: bool) -> dict[str, Any]:
        return {
            "seg_miou": miou(self.seg) if segments else None,
            "tidy_miou": miou(self.tidy),
            "count_consistency": float(np.mean(self.consistent)),
            "centroid_error_px": float(np.mean(self.centroid)) if self.centroid else None,
            "psnr": float(np.mean(self.psnr)),
            "ssim": float(np.mean(self.ssim)),
            "scenes": len(self.consistent),
        }


def _ground_truth(gt: Mapping[str, Any]) -> ImaginedGoal:
    return ImaginedGoal(gt["messy_semantic"], gt["tidy_semantic"], gt["tidy_rgb"])


def _batches(ds: PairDataset, view: int, limit: int | None, size: int) -> list[dict[str, Any]]:
    pairs = ds.pairs[:limit]
    out = []
    for lo in range(0, len(pairs), size):
        items = [ds.pair(i) for i in pairs[lo : lo + size]]
        b: dict[str, Any] = {
            "messy_rgb": np.stack([p["rgb"][0, view] for p in items]),
            "tidy_rgb": np.stack([p["rgb"][1, view] for p in items]),
            "messy_semantic": np.stack([p["semantic"][0, view] for p in items]),
            "tidy_semantic": np.stack([p["semantic"][1, view] for p in items]),
            "counts": [Counter((p["classes"][p["classes"] >= 0] + SEG_FIRST_OBJECT).tolist()) for p in items],
            "pair_index": [int(p["pair_index"]) for p in items],
        }
        out.append(b)
    return out


def evaluate(
    roots: Sequence[str | Path],
    out: str | Path,
    imaginers: Mapping[str, Imaginer],
    areas: Mapping[int, float] | None = None,
    view: str = "top",
    split: str = "test",
    limit: int | None = None,
    latency_images: int = 20,
    figure_rows: int = 4,
    command: str = "",
    progress: bool = True,
) -> dict[str, Any]:
    """Run every imaginer on the test split of each dataset in ``roots``; write ``results.json``,
    ``results.md`` and the figures (``fig18_rgb.png``, ``fig19_masks.png``) into ``out``.

    Args:
        roots: dataset folders (each with its tidy style in its manifest).
        imaginers: method name -> imaginer.
        areas: typical object area per class id (px), for counting (the segmenter's weights carry one).
        split: the split to measure on (``test``; ``all`` for a dataset of fresh scenes).
        limit: pairs per dataset (default: all of the split).
        latency_images: images timed one by one per method.
        figure_rows: scenes per style in the figures.
    """
    if not imaginers:
        raise ConfigError("no method to evaluate")
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    methods = [*imaginers, "ground_truth"]
    totals = {m: _Tally(areas or {}) for m in methods}
    by_style: dict[str, dict[str, Any]] = {}
    figures: list[dict[str, Any]] = []
    first_rgb: npt.NDArray[np.uint8] | None = None
    for root in roots:
        ds = PairDataset(root, split)
        views = list(ds.manifest["generation"]["views"])
        if view not in views:
            raise ConfigError(f"view {view!r} is not in {root}; it has {', '.join(views)}")
        style = ds.tidy_style
        tallies = {m: _Tally(areas or {}) for m in methods}
        batches = _batches(ds, views.index(view), limit, 32)
        bar = tqdm(batches, desc=f"evaluate {Path(root).name} ({style})", disable=not progress)
        for bi, b in enumerate(bar):
            goals = {m: im.imagine(b["messy_rgb"], style) for m, im in imaginers.items()}
            goals["ground_truth"] = _ground_truth(b)
            for m, g in goals.items():
                tallies[m].add(g, b)
                totals[m].add(g, b)
            if bi == 0:
                k = min(figure_rows, len(b["messy_rgb"]))
                figures.append(
                    {
                        "style": style,
                        "gt": {key: b[key][:k] for key in ("messy_rgb", "tidy_rgb", "messy_semantic", "tidy_semantic")},
                        "goals": {m: g for m, g in goals.items()},
                        "k": k,
                    }
                )
                if first_rgb is None:
                    first_rgb = b["messy_rgb"]
        by_style[style] = {m: tallies[m].summary(m not in NO_SEGMENTATION) for m in methods}
    if first_rgb is None:
        raise ConfigError(f"the {split} splits are empty")
    latency = {m: _latency(im, first_rgb, latency_images) for m, im in imaginers.items()}
    summary = {m: {**totals[m].summary(m not in NO_SEGMENTATION), "latency_ms": latency.get(m)} for m in methods}
    results = {
        "summary": summary,
        "by_style": by_style,
        "settings": {
            "data": [str(r) for r in roots],
            "view": view,
            "split": split,
            "object_area_px": dict(areas or {}),
            "limit": limit,
            "latency_images": latency_images,
        },
        "command": command,
        "torch_threads": torch.get_num_threads(),
        "versions": versions(),
    }
    write_json(outdir / "results.json", results)
    write_text(outdir / "results.md", results_table(results))
    _figures(figures, outdir)
    return results


def _latency(im: Imaginer, rgb: npt.NDArray[np.uint8], n: int) -> float | None:
    if n < 1:
        return None
    imgs = [rgb[i % len(rgb)] for i in range(n + 2)]
    times = []
    for i, img in enumerate(imgs):
        t0 = time.perf_counter()
        im.imagine(img)
        if i >= 2:  # the first calls warm up
            times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1000)


def _fmt(v: Any, pct: bool = False) -> str:
    if v is None:
        return "-"
    return f"{100 * v:.1f} %" if pct else f"{v:.3f}" if abs(v) < 10 else f"{v:.1f}"


def results_table(results: Mapping[str, Any]) -> str:
    """Markdown tables of a results dict: all styles, then each style."""
    head = (
        "| method | seg mIoU | tidy mIoU | count consistency | centroid error (px) | PSNR (dB) | SSIM "
        "| latency (ms) |\n"
        "|---|---|---|---|---|---|---|---|\n"
    )

    def rows(summary: Mapping[str, Any]) -> str:
        return "".join(
            f"| {m} | {_fmt(s['seg_miou'])} | {_fmt(s['tidy_miou'])} | {_fmt(s['count_consistency'], True)} | "
            f"{_fmt(s['centroid_error_px'])} | {_fmt(s['psnr'])} | {_fmt(s['ssim'])} | {_fmt(s.get('latency_ms'))} |\n"
            for m, s in summary.items()
        )

    n = next(iter(results["summary"].values()))["scenes"]
    text = f"All test scenes ({n}):\n\n" + head + rows(results["summary"])
    for style, summary in results["by_style"].items():
        k = next(iter(summary.values()))["scenes"]
        text += f"\nStyle `{style}` ({k} scenes):\n\n" + head + rows(summary)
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


def _figures(figures: list[dict[str, Any]], outdir: Path) -> None:
    rgb_rows, mask_rows = [], []
    rgb_methods = [m for m in ("pix2pix", "cyclegan", "no_latent", "ours", "rule") if m in figures[0]["goals"]]
    mask_methods = [m for m in ("no_latent", "ours", "rule") if m in figures[0]["goals"]]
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
