"""Measures of imagined goals: mask mIoU, typical object areas, centroid error, PSNR and SSIM.

Objects are counted by :mod:`fetch_tidy.counting` (the rule the imaginers and the estimator share),
with the typical areas :func:`object_areas` measures on a dataset.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import numpy.typing as npt
import torch
from torch.nn import functional as F

from fetch_tidy.assignment import match_within_classes
from fetch_tidy.counting import MIN_AREA, components
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES, SEG_FIRST_OBJECT


def confusion(
    pred: npt.NDArray[np.integer], gt: npt.NDArray[np.integer], n: int = NUM_SEG_CLASSES
) -> npt.NDArray[np.int64]:
    """(n, n) confusion counts, rows ground truth, columns prediction."""
    idx = gt.astype(np.int64).ravel() * n + pred.astype(np.int64).ravel()
    return np.bincount(idx, minlength=n * n).reshape(n, n)


def miou(conf: npt.NDArray[np.int64]) -> float:
    """Mean IoU over the classes present (in ground truth or prediction) of a confusion matrix."""
    tp = np.diag(conf).astype(float)
    union = conf.sum(0) + conf.sum(1) - tp
    present = union > 0
    return float((tp[present] / union[present]).mean())


def object_areas(
    instance_masks: Iterable[npt.NDArray[np.integer]],
    classes: Iterable[npt.NDArray[np.integer]],
    percentile: float = 60,
) -> dict[int, float]:
    """Typical visible area (px) per class id: a percentile of the objects' areas in instance masks.

    ``classes[k]`` lists the class index (into ``OBJECT_NAMES``, -1 for empty slots) of each slot
    of instance mask ``k``; slot ``j`` has instance id ``SEG_FIRST_OBJECT + j``. The 60th
    percentile rather than the median: partly hidden objects pull the median down.
    """
    seen: dict[int, list[int]] = {}
    for inst, cls in zip(instance_masks, classes, strict=True):
        ids, counts = np.unique(inst, return_counts=True)
        area = dict(zip(ids.tolist(), counts.tolist(), strict=True))
        for slot, c in enumerate(cls):
            if c >= 0 and area.get(SEG_FIRST_OBJECT + slot, 0) >= MIN_AREA:
                seen.setdefault(int(c) + SEG_FIRST_OBJECT, []).append(area[SEG_FIRST_OBJECT + slot])
    return {c: float(np.percentile(v, percentile)) for c, v in sorted(seen.items())}


def centroid_errors(pred: npt.NDArray[np.integer], gt: npt.NDArray[np.integer]) -> list[float]:
    """Distances (px) between matched object centroids of two masks, matched per class by optimal
    assignment; unmatched objects (a count mismatch) give no distance."""
    p, g = components(pred), components(gt)
    matches = match_within_classes(
        [c.cls for c in p], [c.centroid for c in p], [c.cls for c in g], [c.centroid for c in g]
    )
    return [m.distance for m in matches]


def psnr(pred: torch.Tensor, gt: torch.Tensor) -> torch.Tensor:
    """PSNR (dB) per image of (B, 3, H, W) images in [0, 1]."""
    mse = ((pred - gt) ** 2).flatten(1).mean(1).clamp_min(1e-10)
    return 10 * torch.log10(1 / mse)


def ssim(pred: torch.Tensor, gt: torch.Tensor, window: int = 11, sigma: float = 1.5) -> torch.Tensor:
    """SSIM per image (Wang et al. 2004: Gaussian window, C1 = 0.01^2, C2 = 0.03^2, mean over channels)."""
    x = torch.arange(window, dtype=torch.float32) - window // 2
    g = torch.exp(-(x**2) / (2 * sigma**2))
    g = g / g.sum()
    k = (g[:, None] * g[None, :]).expand(pred.shape[1], 1, window, window).contiguous()

    def blur(t: torch.Tensor) -> torch.Tensor:
        return F.conv2d(t, k, groups=pred.shape[1])

    mu_x, mu_y = blur(pred), blur(gt)
    sxx = blur(pred * pred) - mu_x**2
    syy = blur(gt * gt) - mu_y**2
    sxy = blur(pred * gt) - mu_x * mu_y
    c1, c2 = 0.01**2, 0.03**2
    m = ((2 * mu_x * mu_y + c1) * (2 * sxy + c2)) / ((mu_x**2 + mu_y**2 + c1) * (sxx + syy + c2))
    return m.flatten(1).mean(1)
