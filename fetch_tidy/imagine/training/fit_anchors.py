"""Fitting the anchored form of a line style (:func:`~fetch_tidy.imagine.networks.packing.anchored_lines`:
each class's line centred near where its objects stand) to example pairs, for a style whose
lines do not explain its examples (:func:`~fetch_tidy.imagine.training.fit_packing.fit_style`
tries it then)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import torch

from fetch_tidy.assignment import match_within_classes
from fetch_tidy.errors import SceneError
from fetch_tidy.imagine.networks.packing import (
    HEIGHT,
    N_OBJ,
    anchored_coefficients,
    anchored_lines,
    back_project,
    line_offsets,
    seen_on_table,
)
from fetch_tidy.scene.table import Table

if TYPE_CHECKING:  # fit_packing uses this fitter: its types are named here only
    from fetch_tidy.imagine.training.fit_packing import Example, PackFit


class AnchorFitter:
    """Fits the anchored form (:func:`~fetch_tidy.imagine.networks.packing.anchored_lines`) of a
    style: the way its lines run, the gap in a line and the lift by a grid search on each line's
    shape around its true centre; then the gap between lines by a grid search on whole layouts."""

    def __init__(
        self,
        examples: Sequence[Example],
        where: Sequence[npt.NDArray[np.float32]],
        camera: torch.Tensor,
        size: tuple[int, int],
        cfg: PackFit,
    ) -> None:
        self.camera, self.size, self.cfg = camera.to(torch.float64).numpy(), size, cfg
        self.cls = [list(c) for c, _, _ in examples]
        self.true = [np.asarray(xy, dtype=np.float64).reshape(-1, 2) for _, _, xy in examples]
        self.where = [np.asarray(w, dtype=np.float64).reshape(len(c), -1) for w, c in zip(where, self.cls, strict=True)]
        self.scale = np.array([(size[0] - 1) / 2, (size[1] - 1) / 2])

    def project(self, xy: npt.NDArray[np.float64], z: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Image places of table points ``xy`` (..., N, 2) at heights ``z`` (N,)."""
        world = np.concatenate([xy, np.broadcast_to(z[:, None], (*xy.shape[:-1], 1)), np.ones((*xy.shape[:-1], 1))], -1)
        uvw = world @ self.camera.T
        return uvw[..., :2] / uvw[..., 2:3] / self.scale - 1

    def heights(self, i: int, lift: float) -> npt.NDArray[np.float64]:
        return Table().height + lift * HEIGHT[self.cls[i]]

    def here(self, i: int, seen_lift: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
        """(table x, y now, shown) of example ``i``'s objects, seen back from the messy image with
        each class's ``seen_lift`` (scalar or (N_OBJ,))."""
        w = self.where[i]
        return seen_on_table(self.camera, self.size, w[:, :2], self.cls[i], seen_lift), w[:, 5] > 0.5

    def seen(self, idx: Sequence[int], lift: float) -> list[tuple[Any, ...]]:
        """Per example of ``idx`` at ``lift``: where its objects stand now, which are shown, their
        heights and their true tidy places seen back onto the table."""
        out = []
        for i in idx:
            here, shown = self.here(i, lift)
            z = self.heights(i, lift)
            out.append((i, here, shown, z, back_project(self.camera, self.size, self.true[i], z)))
        return out

    def shape(
        self, seen: Sequence[tuple[Any, ...]], angle: float, gaps: npt.NDArray[np.float64]
    ) -> npt.NDArray[np.float64]:
        """Mean pixel error (clipped at 2 px) of the objects of examples ``seen`` (:meth:`seen`) for
        each gap of ``gaps``, each line put at the centre of its objects' true places."""
        along = np.array([np.cos(angle), np.sin(angle)])
        centres, coefs, zs, trues = [], [], [], []
        width = 2 * Table().work_half_width
        for i, here, shown, z, true_xy in seen:
            coef, members_of = anchored_coefficients(self.cls[i], here, shown, angle, float(np.median(gaps)), width)
            for members in members_of:
                centres.append(np.tile(true_xy[members].mean(0), (len(members), 1)))
                coefs.append(coef[members, :2])
                zs.append(z[members])
                trues.append(self.true[i][members])
        c, k, z, t = (np.concatenate(v) for v in (centres, coefs, zs, trues))
        xy = c[None] + (k[None, :, 0] + k[None, :, 1] * gaps[:, None])[..., None] * along
        err = np.linalg.norm((self.project(xy, z) - t[None]) * self.scale, axis=-1)
        return np.minimum(err, 2.0).mean(1)

    def layout_errors(self, fit: dict[str, Any], i: int) -> npt.NDArray[np.float64]:
        """Pixel error of each object of example ``i`` laid out by anchored ``fit`` (inf where the
        lines find no room), each object of a class matched to the nearest true place of its class
        (objects of one class are alike: the arrangement judge matches them so too)."""
        gap, group_gap, _ = fit["spacing"]
        here, shown = self.here(i, fit["seen_lift"])
        try:
            coef, centre = anchored_lines(self.cls[i], here, shown, fit["angle"], gap, group_gap, fit["centre"])
        except SceneError:
            return np.full(len(self.cls[i]), np.inf)
        xy = centre + line_offsets(coef, fit["angle"], gap, group_gap)
        got = self.project(xy, self.heights(i, fit["lift"]))
        out = np.zeros(len(got))
        for m in match_within_classes(self.cls[i], got * self.scale, self.cls[i], self.true[i] * self.scale):
            out[m.i] = m.distance
        return out

    def seen_lifts(self, idx: Sequence[int], lift: float) -> npt.NDArray[np.float64]:
        """Each class's lift in the messy images: the one whose seen centre of a line's objects lies
        nearest the line's true centre (errors clipped at 3 cm: a line moved aside by another does not
        count), by a grid search per class (the tidy ``lift`` for a class the examples lack)."""
        grid = np.arange(self.cfg.anchor_lifts[0], self.cfg.anchor_lifts[1] + 1e-9, self.cfg.anchor_lifts[2] / 2)
        cost = np.zeros((len(grid), N_OBJ))
        for i in idx:
            true_xy = back_project(self.camera, self.size, self.true[i], self.heights(i, lift))
            for g, value in enumerate(grid):
                here, shown = self.here(i, value)
                for c in set(self.cls[i]):
                    members = [t for t, k in enumerate(self.cls[i]) if k == c and shown[t]]
                    if members:
                        off = np.linalg.norm(here[members].mean(0) - true_xy[members].mean(0))
                        cost[g, c] += min(float(off), 0.03)
        out = grid[np.argmin(cost, 0)]
        out[~cost.any(0)] = lift
        return out

    def fit(self, train: Sequence[int], centre: npt.NDArray[np.float64]) -> dict[str, Any]:
        cfg = self.cfg
        sample = list(train[: cfg.anchor_sample])
        gaps = np.arange(cfg.anchor_gaps[0], cfg.anchor_gaps[1] + 1e-9, cfg.anchor_gaps[2])
        best = (math.inf, 0.0, 0.0, 0.0)
        for lift in np.arange(cfg.anchor_lifts[0], cfg.anchor_lifts[1] + 1e-9, cfg.anchor_lifts[2]):
            seen = self.seen(sample, float(lift))  # the same for every way the lines may run
            for a in range(4):
                err = self.shape(seen, a * math.pi / 2, gaps)
                j = int(np.argmin(err))
                best = min(best, (float(err[j]), a * math.pi / 2, float(lift), float(gaps[j])))
        _, angle, lift, gap = best
        fit = {
            "key": np.zeros(N_OBJ),
            "angle": angle,
            "sign": 1.0,
            "spacing": np.array([gap, 0.0, 0.0]),
            "centre": np.asarray(centre, dtype=np.float64),
            "lift": lift,
            "width": 2 * Table().work_half_width,
            "anchored": True,
            "seen_lift": self.seen_lifts(sample, lift),
        }
        scored = (math.inf, math.inf, 0.0)
        for group_gap in np.arange(cfg.anchor_group_gaps[0], cfg.anchor_group_gaps[1] + 1e-9, cfg.anchor_group_gaps[2]):
            fit["spacing"] = np.array([gap, group_gap, group_gap])
            errs = [self.layout_errors(fit, i) for i in sample]
            wrong = sum(float(e.max()) > cfg.tolerance_px for e in errs)
            scored = min(scored, (wrong, float(np.minimum(np.concatenate(errs), 2.0).mean()), float(group_gap)))
        fit["spacing"] = np.array([gap, scored[2], scored[2]])
        return fit
