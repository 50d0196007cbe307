"""Side-by-side evaluation of goal imaginers on the validation split of train sets, or (``final``)
on frozen test sets (:mod:`fetch_tidy.imagine.evaluation.test_set`).

Per method (see :func:`evaluate`): ``seg_miou`` (segmentation of the messy image; ``None`` for
methods that do not segment it), ``tidy_miou`` (imagined tidy mask vs ground truth),
``count_consistency`` (share of scenes whose imagined tidy mask holds exactly the input's objects
by class and count), ``centroid_error_px`` (mean distance of matched object centroids, imagined
vs ground-truth tidy mask), ``psnr`` and ``ssim`` (tidy RGB vs ground truth) and ``latency_ms``
(median time of one image's imagination, batch 1); with the object models (``shapes``), also
``goal_tidy`` and ``goal_at_canonical``: the goal read as the robot reads it, judged by the
rule-free judge and held to the true tidy poses (:mod:`~fetch_tidy.imagine.evaluation.goal_reading`).
The ``ground_truth`` row applies the same measures to the ground-truth tidy images: the ceiling the
counting (and the reading) can reach.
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
from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.data.sheet import colorize
from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.counters import ComponentCounter, ObjectCounter
from fetch_tidy.imagine.evaluation.goal_reading import GoalReading
from fetch_tidy.imagine.evaluation.metrics import centroid_errors, confusion, miou, psnr, ssim
from fetch_tidy.imagine.evaluation.test_set import FrozenTestSet
from fetch_tidy.imagine.imaginer import ImaginedGoal
from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT
from fetch_tidy.versions import versions

#: Methods whose ``semantic_mask`` is not part of how they imagine (the image-to-image baselines).
NO_SEGMENTATION = ("pix2pix", "cyclegan")


class Imaginer(Protocol):
    """What :func:`evaluate` runs: ``imagine(rgb batch, style) -> ImaginedGoal``, on the sets whose
    style it ``can_imagine``."""

    def imagine(self, rgb: npt.ArrayLike, style: str | None = None) -> ImaginedGoal: ...

    def can_imagine(self, style: str) -> bool: ...


class _Tally:
    def __init__(self, counter: ObjectCounter, baseline: ObjectCounter) -> None:
        self.counter = counter
        self.baseline = baseline
        self.seg = np.zeros((1, 1), np.int64)
        self.tidy = np.zeros((1, 1), np.int64)
        self.consistent: list[bool] = []
        self.consistent_baseline: list[bool] = []
        self.centroid: list[float] = []
        self.psnr: list[float] = []
        self.ssim: list[float] = []
        self.goal_tidy: list[bool] = []
        self.goal_at_canonical: list[bool] = []

    def add(self, goal: ImaginedGoal, gt: Mapping[str, Any], judged: list[tuple[bool, bool]] | None = None) -> None:
        """Tally a batch's goals; ``judged``: (goal_tidy, goal_at_canonical) of each (:class:`GoalReading`)."""
        for tidy, at_canonical in judged or []:
            self.goal_tidy.append(tidy)
            self.goal_at_canonical.append(at_canonical)
        self.seg = self.seg + confusion(goal.semantic_mask, gt["messy_semantic"])
        self.tidy = self.tidy + confusion(goal.tidy_mask, gt["tidy_semantic"])
        counted, by_baseline = self.counter.count(goal.tidy_mask), self.baseline.count(goal.tidy_mask)
        for got, base, want in zip(counted, by_baseline, gt["counts"], strict=True):
            self.consistent.append(got == want)
            self.consistent_baseline.append(base == want)
        for mask, gmask in zip(goal.tidy_mask, gt["tidy_semantic"], strict=True):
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
            "count_consistency_components": float(np.mean(self.consistent_baseline)),
            "centroid_error_px": float(np.mean(self.centroid)) if self.centroid else None,
            "psnr": float(np.mean(self.psnr)),
            "ssim": float(np.mean(self.ssim)),
            "goal_tidy": float(np.mean(self.goal_tidy)) if self.goal_tidy else None,
            "goal_at_canonical": float(np.mean(self.goal_at_canonical)) if self.goal_at_canonical else None,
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
            "classes": [p["classes"] for p in items],
            "tidy_poses": [p["poses"][1] for p in items],
            "K": items[0]["intrinsics"][view] if items else None,
            "T": [p["extrinsics"][1, view] for p in items],
        }
        out.append(b)
    return out


def evaluate(
    roots: Sequence[str | Path],
    out: str | Path,
    imaginers: Mapping[str, Imaginer],
    counter: ObjectCounter | None = None,
    areas: Mapping[int, float] | None = None,
    view: str = "top",
    final: bool = False,
    limit: int | None = None,
    latency_images: int = 20,
    figure_rows: int = 4,
    command: str = "",
    progress: bool = True,
    shapes: Mapping[str, npt.NDArray[np.float64]] | None = None,
) -> dict[str, Any]:
    """Run every imaginer on the val split of each train set in ``roots``, or (``final``) on every
    pair of each frozen test set; write ``results.json``, ``results.md`` and the figures
    (``fig18_rgb.png``, ``fig19_masks.png``) into ``out``.

    Args:
        roots: dataset folders (each with its tidy style in its manifest).
        imaginers: method name -> imaginer.
        counter: counts the objects of every imagined (and true) tidy mask (default: connected
            components split by ``areas``); ``count_consistency`` is by it.
        areas: typical object area per class id (px): the connected-components baseline
            (``count_consistency_components``; the segmenter's weights carry the table).
        final: measure on frozen test sets (each dataset must be one) rather than val splits.
        limit: pairs per dataset (default: all of the split).
        latency_images: images timed one by one per method.
        figure_rows: scenes per style in the figures.
        shapes: the object models (:func:`~fetch_tidy.perception.geometric.model_shapes` of the
            sets' object set): read every goal as the robot does and judge it (``goal_tidy``,
            ``goal_at_canonical``); None: not read (reading costs some 0.1 s a scene).
    """
    if not imaginers:
        raise ConfigError("no method to evaluate")
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    methods = [*imaginers, "ground_truth"]
    baseline = ComponentCounter(areas)
    judge = counter if counter is not None else baseline
    totals = {m: _Tally(judge, baseline) for m in methods}
    by_set: dict[str, dict[str, Any]] = {}
    figures: list[dict[str, Any]] = []
    first_rgb: npt.NDArray[np.uint8] | None = None
    for root in roots:
        ds = FrozenTestSet(root) if final else PairDataset(root, "val")
        views = list(ds.manifest["generation"]["views"])
        if view not in views:
            raise ConfigError(f"view {view!r} is not in {root}; it has {', '.join(views)}")
        style = ds.tidy_style
        able = {m: im for m, im in imaginers.items() if im.can_imagine(style)}
        tallies = {m: _Tally(judge, baseline) for m in [*able, "ground_truth"]}
        batches = _batches(ds, views.index(view), limit, 32)
        gen_size = ds.manifest["generation"]["size"]
        reading = None if shapes is None else GoalReading(shapes, areas or {}, gen_size, style)
        bar = tqdm(batches, desc=f"evaluate {Path(root).name} ({style})", disable=not progress)
        for bi, b in enumerate(bar):
            goals = {m: im.imagine(b["messy_rgb"], style) for m, im in able.items()}
            goals["ground_truth"] = _ground_truth(b)
            for m, g in goals.items():
                judged = None if reading is None else _judge(reading, g, b)
                tallies[m].add(g, b, judged)
                totals[m].add(g, b, judged)
            if bi == 0 and len(able) == len(imaginers):  # the figures show sets every method imagines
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
        gen, env = ds.manifest["generation"], ds.manifest["env"]
        by_set[Path(root).name] = {
            "style": style,
            "role": ds.role,
            "multisets": gen.get("multisets", "all"),
            "objects": f"{env.get('min_objects')}-{env.get('max_objects')}",
            "summary": {m: tallies[m].summary(m not in NO_SEGMENTATION) for m in tallies},
        }
    split = "test" if final else "val"
    if first_rgb is None:
        raise ConfigError(f"the {split} splits are empty")
    latency = {m: _latency(im, first_rgb, latency_images) for m, im in imaginers.items()}
    summary = {
        m: {**totals[m].summary(m not in NO_SEGMENTATION), "latency_ms": latency.get(m)}
        for m in methods
        if totals[m].consistent  # a method that could imagine none of the sets' styles has no row
    }
    results = {
        "summary": summary,
        "by_set": by_set,
        "settings": {
            "data": [str(r) for r in roots],
            "view": view,
            "split": split,
            "object_area_px": dict(areas or {}),
            "counter": judge.name,
            "limit": limit,
            "latency_images": latency_images,
        },
        "command": command,
        "torch_threads": torch.get_num_threads(),
        "versions": versions(),
    }
    write_json(outdir / "results.json", results)
    write_text(outdir / "results.md", results_table(results))
    if figures:
        _figures(figures, outdir)
    return results


def _judge(reading: GoalReading, goal: ImaginedGoal, gt: Mapping[str, Any]) -> list[tuple[bool, bool]]:
    """(goal_tidy, goal_at_canonical) of each scene of a batch."""
    return [
        reading.judge(mask, gt["classes"][k], gt["tidy_poses"][k], gt["K"], gt["T"][k])
        for k, mask in enumerate(goal.tidy_mask)
    ]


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
