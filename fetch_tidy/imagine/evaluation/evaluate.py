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
import uuid
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import torch
from tqdm import tqdm

from fetch_tidy.atomic import write_json, write_text
from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.counters import ComponentCounter, ObjectCounter
from fetch_tidy.imagine.evaluation.goal_reading import GoalReading
from fetch_tidy.imagine.evaluation.metrics import centroid_errors, confusion, miou, psnr, ssim
from fetch_tidy.imagine.evaluation.report import figures_png, results_table
from fetch_tidy.imagine.evaluation.test_set import FrozenTestSet
from fetch_tidy.imagine.imaginer import ImaginedGoal
from fetch_tidy.imagine.imaginers import IMAGINERS, Imaginer
from fetch_tidy.parallel import BackendConfig, Resources
from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT
from fetch_tidy.versions import versions


def segments(method: str) -> bool:
    """Whether the goals of ``method`` carry a segmentation of their own (its registration's
    ``segments``; an imaginer not registered by that name is scored as one that segments)."""
    return method not in IMAGINERS.names() or IMAGINERS.get(method).segments


#: Builds the imaginers to evaluate, by method name, in whichever process scores a chunk; picklable
#: (a module-level function or a ``functools.partial`` of one) for the ray backend.
ImaginerFactory = Callable[[], Mapping[str, Imaginer]]

#: Scenes per evaluation task (a multiple of the batch, so every backend imagines the same batches).
CHUNK_SCENES = 64
BATCH = 32


class _Tally:
    """The scores of one method over some scenes; tallies of chunks merge (in chunk order) into a set's."""

    def __init__(self) -> None:
        self.seg = np.zeros((1, 1), np.int64)
        self.tidy = np.zeros((1, 1), np.int64)
        self.consistent: list[bool] = []
        self.consistent_baseline: list[bool] = []
        self.centroid: list[float] = []
        self.psnr: list[float] = []
        self.ssim: list[float] = []
        self.goal_tidy: list[bool] = []
        self.goal_at_canonical: list[bool] = []

    def add(
        self,
        goal: ImaginedGoal,
        gt: Mapping[str, Any],
        counters: tuple[ObjectCounter, ObjectCounter],
        judged: list[tuple[bool, bool]] | None = None,
    ) -> None:
        """Tally a batch's goals, counted by ``counters`` (the judge's, the components baseline);
        ``judged``: (goal_tidy, goal_at_canonical) of each (:class:`GoalReading`)."""
        counter, baseline = counters
        for tidy, at_canonical in judged or []:
            self.goal_tidy.append(tidy)
            self.goal_at_canonical.append(at_canonical)
        self.seg = _add_confusion(self.seg, confusion(goal.semantic_mask, gt["messy_semantic"]))
        self.tidy = _add_confusion(self.tidy, confusion(goal.tidy_mask, gt["tidy_semantic"]))
        counted, by_baseline = counter.count(goal.tidy_mask), baseline.count(goal.tidy_mask)
        for got, base, want in zip(counted, by_baseline, gt["counts"], strict=True):
            self.consistent.append(got == want)
            self.consistent_baseline.append(base == want)
        for mask, gmask in zip(goal.tidy_mask, gt["tidy_semantic"], strict=True):
            self.centroid += centroid_errors(mask, gmask)
        pred = torch.from_numpy(goal.tidy_rgb).permute(0, 3, 1, 2).float() / 255
        ref = torch.from_numpy(gt["tidy_rgb"]).permute(0, 3, 1, 2).float() / 255
        self.psnr += psnr(pred, ref).tolist()
        self.ssim += ssim(pred, ref).tolist()

    def merge(self, other: _Tally) -> None:
        """Append ``other``'s scenes (those of a later chunk)."""
        self.seg = _add_confusion(self.seg, other.seg)
        self.tidy = _add_confusion(self.tidy, other.tidy)
        for key in ("consistent", "consistent_baseline", "centroid", "psnr", "ssim", "goal_tidy", "goal_at_canonical"):
            getattr(self, key).extend(getattr(other, key))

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


def _add_confusion(a: npt.NDArray[np.int64], b: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """Sum of two confusion matrices of possibly different sizes (classes seen so far)."""
    n = max(a.shape[0], b.shape[0])
    out = np.zeros((n, n), np.int64)
    out[: a.shape[0], : a.shape[1]] += a
    out[: b.shape[0], : b.shape[1]] += b
    return out


def _ground_truth(gt: Mapping[str, Any]) -> ImaginedGoal:
    return ImaginedGoal(gt["messy_semantic"], gt["tidy_semantic"], gt["tidy_rgb"])


def _open(root: str | Path, final: bool) -> PairDataset:
    return FrozenTestSet(root) if final else PairDataset(root, "val")


def _batch(ds: PairDataset, view: int, indices: Sequence[int]) -> dict[str, Any]:
    items = [ds.pair(i) for i in indices]
    return {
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


@dataclass(frozen=True)
class _Job:
    """What one evaluation task does: score the scenes ``lo:hi`` of one set, or (``latency``) time
    each method on the first scenes of ``root``. ``token`` names the run's imaginers (a process
    that scores several chunks of one run builds them once)."""

    token: str
    imaginers: ImaginerFactory
    root: str
    final: bool
    view: str
    lo: int = 0
    hi: int = 0
    shapes: Mapping[str, npt.NDArray[np.float64]] | None = None
    figure_rows: int = 0
    latency: int = 0
    torch_threads: int = 1


_BUILT: dict[str, Mapping[str, Imaginer]] = {}


def _imaginers(job: _Job) -> Mapping[str, Imaginer]:
    """The run's imaginers in this process, built on first use (one run's at a time)."""
    if job.token not in _BUILT:
        _release()
        _BUILT[job.token] = job.imaginers()
    return _BUILT[job.token]


def _release() -> None:
    for built in _BUILT.values():
        for im in built.values():
            im.close()
    _BUILT.clear()


def _evaluation_task(job: _Job) -> dict[str, Any]:
    """Score one chunk (tallies per method, the figure scenes of a set's first chunk), or time the methods."""
    torch.set_num_threads(job.torch_threads)  # the same arithmetic in every process that scores a run
    imaginers = _imaginers(job)
    if not imaginers:
        raise ConfigError("no method to evaluate")
    ds = _open(job.root, job.final)
    views = list(ds.manifest["generation"]["views"])
    view = views.index(job.view)
    if job.latency:
        rgb = _batch(ds, view, ds.pairs[:BATCH])["messy_rgb"]
        return {"latency": {m: _latency(im, rgb, job.latency) for m, im in imaginers.items()}}
    style = ds.tidy_style
    able = {m: im for m, im in imaginers.items() if im.can_imagine(style)}
    first = next(iter(imaginers.values()))
    counters = (first.counter, ComponentCounter(first.object_area))
    reading = None
    if job.shapes is not None:
        reading = GoalReading(job.shapes, first.object_area or {}, ds.manifest["generation"]["size"], style)
    tallies = {m: _Tally() for m in [*able, "ground_truth"]}
    figure = None
    for lo in range(job.lo, job.hi, BATCH):
        b = _batch(ds, view, ds.pairs[lo : min(job.hi, lo + BATCH)])
        goals = {m: im.imagine(b["messy_rgb"], style) for m, im in able.items()}
        goals["ground_truth"] = _ground_truth(b)
        for m, g in goals.items():
            tallies[m].add(g, b, counters, None if reading is None else _judge(reading, g, b))
        if lo == 0 and job.figure_rows and len(able) == len(imaginers):  # the figures show sets every method imagines
            k = min(job.figure_rows, len(b["messy_rgb"]))
            keys = ("messy_rgb", "tidy_rgb", "messy_semantic", "tidy_semantic")
            figure = {"style": style, "gt": {key: b[key][:k] for key in keys}, "goals": goals, "k": k}
    return {
        "tallies": tallies,
        "figure": figure,
        "methods": list(imaginers),
        "counter": counters[0].name,
        "areas": dict(first.object_area or {}),
    }


def evaluate(
    roots: Sequence[str | Path],
    out: str | Path,
    imaginers: ImaginerFactory,
    view: str = "top",
    final: bool = False,
    limit: int | None = None,
    latency_images: int = 20,
    figure_rows: int = 4,
    command: str = "",
    progress: bool = True,
    shapes: Mapping[str, npt.NDArray[np.float64]] | None = None,
    backend: BackendConfig | None = None,
    gpus_per_task: float = 0.0,
) -> dict[str, Any]:
    """Run every imaginer on the val split of each train set in ``roots``, or (``final``) on every
    pair of each frozen test set; write ``results.json``, ``results.md`` and the figures
    (``fig18_rgb.png``, ``fig19_masks.png``) into ``out``.

    The scenes are scored in chunks of :data:`CHUNK_SCENES`, one task each on ``backend``
    (default: in this process); every backend gives the same results.

    Args:
        roots: dataset folders (each with its tidy style in its manifest).
        imaginers: builds the methods, by name (each process that scores chunks builds them once).
            The first method's ``counter`` counts the objects of every imagined (and true) tidy
            mask (``count_consistency``), and connected components split by its ``object_area``
            give the baseline (``count_consistency_components``).
        final: measure on frozen test sets (each dataset must be one) rather than val splits.
        limit: pairs per dataset (default: all of the split).
        latency_images: images timed one by one per method.
        figure_rows: scenes per style in the figures.
        shapes: the object models (:func:`~fetch_tidy.perception.geometric.model_shapes` of the
            sets' object set): read every goal as the robot does and judge it (``goal_tidy``,
            ``goal_at_canonical``); None: not read (reading costs some 0.1 s a scene).
        backend: where the chunks are scored (:mod:`fetch_tidy.parallel`); None: this process.
        gpus_per_task: GPUs each task asks the backend for (ray: it sees only those, and a learned
            imaginer runs on a GPU it sees); results match across backends on one kind of device.
    """
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    threads = torch.get_num_threads()
    token = uuid.uuid4().hex
    base = _Job(token, imaginers, "", final, view, shapes=shapes, figure_rows=figure_rows, torch_threads=threads)
    jobs, sets = _chunks(roots, base, final, view, limit)
    split = "test" if final else "val"
    timing = replace(base, root=str(roots[0]), latency=latency_images, shapes=None) if latency_images > 0 else None
    resources = Resources(cpus=threads, gpus=gpus_per_task)
    done, latency, ran_on = _score(jobs, timing, backend, resources, f"evaluate ({split})", progress)
    totals, by_set, figures = _gather(sets, done)
    methods = [*done[0]["methods"], "ground_truth"]
    summary = {
        m: {**totals[m].summary(segments(m)), "latency_ms": latency.get(m)}
        for m in methods
        if m in totals  # a method that could imagine none of the sets' styles has no row
    }
    settings: dict[str, Any] = {"data": [str(r) for r in roots], "view": view, "split": split}
    settings.update(object_area_px=done[0]["areas"], counter=done[0]["counter"], limit=limit)
    settings["latency_images"] = latency_images
    results: dict[str, Any] = {"summary": summary, "by_set": by_set, "settings": settings, "command": command}
    results.update(torch_threads=threads, run=ran_on, versions=versions())
    write_json(outdir / "results.json", results)
    write_text(outdir / "results.md", results_table(results))
    if figures:
        figures_png(figures, outdir, segments)
    return results


def _chunks(
    roots: Sequence[str | Path], base: _Job, final: bool, view: str, limit: int | None
) -> tuple[list[_Job], list[tuple[str, PairDataset, list[int]]]]:
    """The scoring tasks of every set (chunks of :data:`CHUNK_SCENES`), and each set with its tasks' indices."""
    jobs: list[_Job] = []
    sets: list[tuple[str, PairDataset, list[int]]] = []
    size = None
    for root in roots:
        ds = _open(root, final)
        gen = ds.manifest["generation"]
        views = list(gen["views"])
        if view not in views:
            raise ConfigError(f"view {view!r} is not in {root}; it has {', '.join(views)}")
        if size is not None and list(gen["size"]) != size:
            raise ConfigError(
                f"{root} holds {gen['size'][0]}x{gen['size'][1]} images and {roots[0]} {size[0]}x{size[1]}: "
                "the sets of one evaluation share one image size"
            )
        size = list(gen["size"])
        if not ds.pairs:
            split = "test" if final else "val"
            raise ConfigError(
                f"{root}'s {split} split is empty ({gen['pairs']} pairs; the val split is pairs 8 and 9 of every "
                "ten): give sets of at least 10 pairs"
            )
        n = len(ds.pairs[:limit])
        first = len(jobs)
        jobs += [replace(base, root=str(root), lo=lo, hi=min(n, lo + CHUNK_SCENES)) for lo in range(0, n, CHUNK_SCENES)]
        sets.append((str(root), ds, list(range(first, len(jobs)))))
    if not jobs:
        raise ConfigError(f"the {'test' if final else 'val'} splits are empty")
    return jobs, sets


def _score(
    jobs: list[_Job],
    timing: _Job | None,
    backend: BackendConfig | None,
    resources: Resources,
    desc: str,
    progress: bool,
) -> tuple[dict[int, dict[str, Any]], dict[str, float | None], dict[str, Any]]:
    """Run the scoring tasks, then (``timing``) the latency task; their results by task index, the
    latencies, and where they ran."""
    done: dict[int, dict[str, Any]] = {}
    latency: dict[str, float | None] = {}
    with (backend or BackendConfig("local")).make() as runner:
        ran_on = runner.describe()
        t0 = time.perf_counter()
        bar = tqdm(total=sum(j.hi - j.lo for j in jobs), unit="scene", desc=desc, disable=not progress)
        try:
            for i, result in runner.run(_evaluation_task, jobs, resources):
                done[i] = result
                bar.update(jobs[i].hi - jobs[i].lo)
            if timing is not None:  # timed once every scoring task is done, so that none shares the cores
                for _, result in runner.run(_evaluation_task, [timing], resources):
                    latency = result["latency"]
        finally:
            bar.close()
            _release()
        ran_on.update(tasks=len(jobs) + (timing is not None), wall_time_s=round(time.perf_counter() - t0, 2))
    return done, latency, ran_on


def _gather(
    sets: list[tuple[str, PairDataset, list[int]]], done: dict[int, dict[str, Any]]
) -> tuple[dict[str, _Tally], dict[str, dict[str, Any]], list[dict[str, Any]]]:
    """The tallies of all sets, each set's summary, and the figures' scenes."""
    totals: dict[str, _Tally] = {}
    by_set: dict[str, dict[str, Any]] = {}
    figures: list[dict[str, Any]] = []
    for root, ds, chunk_ids in sets:
        tallies: dict[str, _Tally] = {}
        for i in chunk_ids:  # in chunk order: the same lists, so the same means, on every backend
            for m, t in done[i]["tallies"].items():
                tallies.setdefault(m, _Tally()).merge(t)
                totals.setdefault(m, _Tally()).merge(t)
            if done[i]["figure"] is not None:
                figures.append(done[i]["figure"])
        gen, env = ds.manifest["generation"], ds.manifest["env"]
        by_set[Path(root).name] = {
            "style": ds.tidy_style,
            "role": ds.role,
            "multisets": gen.get("multisets", "all"),
            "objects": f"{env.get('min_objects')}-{env.get('max_objects')}",
            "summary": {m: tallies[m].summary(segments(m)) for m in tallies},
        }
    return totals, by_set, figures


def _judge(reading: GoalReading, goal: ImaginedGoal, gt: Mapping[str, Any]) -> list[tuple[bool, bool]]:
    """(goal_tidy, goal_at_canonical) of each scene of a batch."""
    return [
        reading.judge(mask, gt["classes"][k], gt["tidy_poses"][k], gt["K"], gt["T"][k], goal.headings)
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
