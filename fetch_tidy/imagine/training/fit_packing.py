"""Fitting a line style's numbers (:class:`~fetch_tidy.imagine.networks.packing.LinePacking`) to example pairs.

For one style, from the objects of its pairs (class, rank within class, place in the tidy image):

* the frame (which way lines run and stack): each of the eight axis-aligned frames is fitted
  briefly and the one that explains the examples best is kept, then fitted in full;
* the class order: a ranking (Bradley-Terry) of which class comes first, from the examples' true
  places seen in that frame (a lower line first, then the higher end of a line);
* the gaps, the block's centre and the lift: Adam on the places' squared pixel error, clipped
  at 2 px so that an object whose line breaks wrongly while the numbers are off does not pull them;
* the line length: a grid search (the breaks are not differentiable), every ``search_every`` steps
  and at the end; then a finer search around the best, over every training pair, for the length
  that lays out the most whole scenes right (a line that ends within a few millimetres of the
  bar breaks where the examples break it, though the fitted gaps are a fraction of a millimetre
  off).

Beside the places, each class's heading in the style (:func:`fit_headings`): the yaw its
objects stand at in the examples' tidy scenes, where they agree on one.

A fifth of the pairs is kept out; the style is packed only when its fit places at least
``min_share`` of their objects within ``tolerance_px`` of their true places (a style the packing
cannot explain, e.g. ``in_place``, is left to the placer).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import torch
from torch.nn import functional as F

from fetch_tidy.imagine.networks.packing import (
    HEIGHT,
    N_OBJ,
    back_project,
    frame_axes,
    line_coefficients,
    project_places,
)
from fetch_tidy.imagine.training.fit_anchors import AnchorFitter
from fetch_tidy.scene.catalog import OBJECT_NAMES, object_info
from fetch_tidy.scene.table import Table

#: One example scene: class indices, ranks within class, true places (image coordinates in [-1, 1]).
Example = tuple[Sequence[int], Sequence[int], Sequence[tuple[float, float]]]
#: The eight axis-aligned frames tried: (angle of the lines on the table, side they stack to).
FRAMES = [(a * math.pi / 2, s) for a in range(4) for s in (1.0, -1.0)]


@dataclass(frozen=True)
class PackFit:
    """Settings of a fit: steps of the brief fit of each frame and of the full one, Adam's rate,
    the line-length grid (metres), how often it is searched and the step of the final finer search
    around the best, and the acceptance bar; for anchored lines, the grids (start, stop, step) of
    the lift, the gap in a line and the gap between lines (metres), and how many examples each
    grid search reads."""

    brief_steps: int = 60
    steps: int = 400
    lr: float = 1e-3
    batch: int = 128
    widths: tuple[float, float, float] = (0.2, 1.5, 0.01)
    search_every: int = 50
    fine_step: float = 0.0005
    tolerance_px: float = 3.0
    min_share: float = 0.95
    seed: int = 0
    anchor_lifts: tuple[float, float, float] = (0.0, 1.0, 0.1)
    anchor_gaps: tuple[float, float, float] = (0.0, 0.1, 0.001)
    anchor_group_gaps: tuple[float, float, float] = (0.0, 0.15, 0.005)
    anchor_sample: int = 300


class _Fit:
    """The numbers of one style while they are fitted."""

    def __init__(self, frame: tuple[float, float], centre: npt.NDArray[np.float64]) -> None:
        self.angle = torch.tensor(frame[0], dtype=torch.float64)
        self.sign = torch.tensor(frame[1], dtype=torch.float64)
        self.key = np.zeros(N_OBJ)
        # gap, group gap, line gap (m), centre x, y (m), lift (share of height)
        self.p = torch.tensor([0.03, 0.03, 0.05, *centre, 0.5], dtype=torch.float64, requires_grad=True)
        self.width = 0.8

    def result(self) -> dict[str, Any]:
        p = self.p.detach().numpy()
        return {
            "key": self.key.copy(),
            "angle": float(self.angle),
            "sign": float(self.sign),
            "spacing": p[:3].copy(),
            "centre": p[3:5].copy(),
            "lift": float(p[5]),
            "width": self.width,
        }


class _Fitter:
    def __init__(self, examples: Sequence[Example], camera: torch.Tensor, size: tuple[int, int], cfg: PackFit) -> None:
        self.camera, self.size, self.cfg = camera.to(torch.float64), size, cfg
        self.examples = list(examples)
        self.true = [torch.tensor(np.asarray(xy, dtype=np.float64).reshape(-1, 2)) for _, _, xy in self.examples]
        self.scale = torch.tensor([(size[0] - 1) / 2, (size[1] - 1) / 2], dtype=torch.float64)

    def places(self, fit: _Fit, idx: Sequence[int]) -> torch.Tensor:
        gap, group_gap = (float(v) for v in fit.p[:2].detach())
        coef = np.concatenate(
            [
                line_coefficients(self.examples[i][0], self.examples[i][1], fit.key, gap, group_gap, fit.width)
                for i in idx
            ]
        )
        cls = torch.tensor([c for i in idx for c in self.examples[i][0]], dtype=torch.long)
        n = len(cls)
        p = fit.p
        return project_places(
            torch.from_numpy(coef),
            cls,
            fit.angle.expand(n),
            fit.sign.expand(n),
            p[:3].expand(n, 3),
            p[3:5].expand(n, 2),
            p[5].expand(n),
            self.camera,
            self.size,
        )

    def errors(self, fit: _Fit, idx: Sequence[int]) -> npt.NDArray[np.float64]:
        """Pixel distance of every object of examples ``idx`` from its true place."""
        with torch.no_grad():
            pred = self.places(fit, idx)
        true = torch.cat([self.true[i] for i in idx])
        return ((pred - true) * self.scale).norm(dim=1).numpy()

    def back_project(self, xy: torch.Tensor, z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Table (x, y) seen at image places ``xy`` (N, 2) on planes of height ``z`` (N,)."""
        return back_project(self.camera.numpy(), self.size, xy.numpy(), z)

    def fit_keys(self, fit: _Fit, idx: Sequence[int]) -> None:
        """The class order: which class the examples put first, seen in the fit's frame."""
        along, across = (v.numpy() for v in frame_axes(fit.angle, fit.sign))
        lift = float(fit.p[5].detach())
        first = []
        for i in idx:
            cls = list(self.examples[i][0])
            pts = self.back_project(self.true[i], Table().height + lift * HEIGHT[cls])
            a, c = pts @ along, pts @ across
            order = np.argsort(c)
            line = np.zeros(len(c), int)
            line[order] = np.concatenate([[0], np.cumsum(np.diff(c[order]) > 0.03)])
            for j in range(len(cls)):
                for k in range(len(cls)):
                    if cls[j] != cls[k] and (line[j] < line[k] or (line[j] == line[k] and a[j] > a[k])):
                        first.append((cls[j], cls[k]))
        if not first:
            fit.key = np.zeros(N_OBJ)
            return
        pairs = torch.tensor(first)
        key = torch.zeros(N_OBJ, dtype=torch.float64, requires_grad=True)
        opt = torch.optim.Adam([key], lr=0.1)
        for _ in range(300):
            loss = F.softplus(key[pairs[:, 0]] - key[pairs[:, 1]]).mean() + 1e-3 * (key**2).sum()
            opt.zero_grad()
            loss.backward()
            opt.step()
        fit.key = key.detach().numpy()

    def search_width(self, fit: _Fit, idx: Sequence[int]) -> None:
        lo, hi, step = self.cfg.widths
        best = (math.inf, fit.width)
        for w in np.arange(lo, hi + 1e-9, step):
            fit.width = float(w)
            best = min(best, (float(np.minimum(self.errors(fit, idx), 2.0).mean()), float(w)))
        fit.width = best[1]

    def refine_width(self, fit: _Fit, idx: Sequence[int]) -> None:
        """The line length within a grid step of the fit's that lays out the most scenes of ``idx``
        with every object within ``tolerance_px`` (ties: the smaller mean clipped error, then the
        length nearest the grid's)."""
        _, _, step = self.cfg.widths
        ends = np.cumsum([len(self.examples[i][0]) for i in idx])[:-1]
        centre = fit.width
        best = (math.inf, math.inf, 0.0, centre)
        for w in np.arange(centre - step, centre + step + 1e-9, self.cfg.fine_step):
            fit.width = float(w)
            err = self.errors(fit, idx)
            wrong = sum(float(e.max()) > self.cfg.tolerance_px for e in np.split(err, ends))
            best = min(best, (wrong, float(np.minimum(err, 2.0).mean()), abs(float(w) - centre), float(w)))
        fit.width = best[3]

    def run(self, fit: _Fit, idx: Sequence[int], steps: int) -> _Fit:
        cfg = self.cfg
        rng = np.random.default_rng(cfg.seed)
        probe = list(rng.choice(idx, min(200, len(idx)), replace=False))
        opt = torch.optim.Adam([fit.p], lr=cfg.lr)
        for s in range(steps):
            for group in opt.param_groups:
                group["lr"] = cfg.lr * (0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * s / steps)))
            if s % cfg.search_every == 0:
                self.fit_keys(fit, idx[:500])
                self.search_width(fit, probe)
            batch = [idx[int(k)] for k in rng.integers(len(idx), size=cfg.batch)]
            err = ((self.places(fit, batch) - torch.cat([self.true[i] for i in batch])) * self.scale).pow(2).sum(1)
            loss = err.clamp(max=4.0).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        self.search_width(fit, probe)
        return fit


def fit_style(
    examples: Sequence[Example],
    camera: torch.Tensor,
    size: tuple[int, int],
    cfg: PackFit | None = None,
    where: Sequence[npt.NDArray[np.float32]] | None = None,
) -> tuple[dict[str, Any], dict[str, float]]:
    """(the numbers of :meth:`LinePacking.set_style`, a report: ``accepted`` (1 or 0), ``anchored``
    (1 or 0), ``median_px`` and ``share_within`` on the kept-out fifth, ``objects``) of a style from
    its example scenes; ``camera`` (3, 4) maps world points to pixels of images of ``size`` (width,
    height). Lines are fitted first; where they do not explain the examples and ``where`` (each
    example's messy-scene features, :func:`~fetch_tidy.imagine.networks.tokens.instance_features`)
    is given, anchored lines are fitted too, and the form that explains more kept-out objects is
    kept (the report's ``lines_share_within``: the lines' share)."""
    cfg = cfg or PackFit()
    rng = np.random.default_rng(cfg.seed)
    order = [int(i) for i in rng.permutation(len(examples))]
    n_check = max(1, len(order) // 5)
    check, train = order[:n_check], order[n_check:]
    fitter = _Fitter(examples, camera, size, cfg)
    all_xy = torch.cat([fitter.true[i] for i in train])
    centre = fitter.back_project(all_xy, np.full(len(all_xy), Table().height)).mean(0)
    tried = []
    for frame in FRAMES:
        fit = fitter.run(_Fit(frame, centre), train, cfg.brief_steps)
        tried.append((float(np.minimum(fitter.errors(fit, train[:300]), 20.0).mean()), frame))
    best = min(tried)[1]
    fit = fitter.run(_Fit(best, centre), train, cfg.steps)
    fitter.refine_width(fit, train)
    result, err = fit.result(), fitter.errors(fit, check)
    lines_share = share = float((err <= cfg.tolerance_px).mean())
    anchored = 0.0
    if share < cfg.min_share and where is not None:
        anchor = AnchorFitter(examples, where, camera, size, cfg)
        tried_fit = anchor.fit(train, centre)
        tried_err = np.concatenate([anchor.layout_errors(tried_fit, i) for i in check])
        tried_share = float((tried_err <= cfg.tolerance_px).mean())
        if tried_share > share:
            result, err, share, anchored = tried_fit, tried_err, tried_share, 1.0
    report = {
        "accepted": float(share >= cfg.min_share),
        "anchored": anchored,
        "median_px": float(np.median(err)),
        "share_within": share,
        "lines_share_within": lines_share,
        "objects": float(len(err)),
    }
    return result, report


@dataclass(frozen=True)
class HeadingFit:
    """When the examples agree on a class's heading: at least ``min_share`` of at least
    ``min_objects`` of its objects stand within ``tolerance_deg`` of one yaw (modulo pi)."""

    tolerance_deg: float = 10.0
    min_share: float = 0.95
    min_objects: int = 5


def fit_headings(objects: Sequence[tuple[int, float]], cfg: HeadingFit | None = None) -> dict[str, npt.NDArray[Any]]:
    """``heading`` (N_OBJ,) yaws in [0, pi) and ``heading_known`` (N_OBJ,) of a style, from the
    (class index, tidy yaw) of its examples' objects: each class's mean heading modulo pi (the
    circular mean of twice the yaws), known where the examples agree on it (:class:`HeadingFit`).
    A class whose footprint looks the same at every heading (a can) has none."""
    cfg = cfg or HeadingFit()
    heading = np.zeros(N_OBJ)
    known = np.zeros(N_OBJ, dtype=bool)
    yaws: dict[int, list[float]] = {}
    for c, yaw in objects:
        yaws.setdefault(int(c), []).append(float(yaw))
    for c, ys in yaws.items():
        if object_info(OBJECT_NAMES[c]).symmetric or len(ys) < cfg.min_objects:
            continue
        twice = np.exp(2j * np.asarray(ys))
        mean = float(np.angle(twice.mean())) / 2 % math.pi
        mean = 0.0 if math.pi - mean < 1e-6 else mean  # a heading of pi is one of 0
        off = np.abs(np.angle(twice * np.exp(-2j * mean))) / 2
        heading[c] = mean
        known[c] = float((off <= math.radians(cfg.tolerance_deg)).mean()) >= cfg.min_share
    return {"heading": heading, "heading_known": known}
