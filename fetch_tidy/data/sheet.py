"""Contact sheets of a paired dataset: messy RGB | messy mask | tidy RGB | tidy mask, one row per pair."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from fetch_tidy.atomic import check_image_path, write_image
from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.errors import ConfigError
from fetch_tidy.scene.catalog import SEG_BACKGROUND, SEG_ROBOT, SEG_TABLE


@functools.cache
def palette() -> np.ndarray:
    """The one colour table of id masks (256, 3) uint8, made once (read-only): background black,
    table grey, robot blue, every other id its own fixed colour."""
    colors = np.random.default_rng(7).integers(60, 255, (256, 3)).astype(np.uint8)
    colors[SEG_BACKGROUND], colors[SEG_TABLE], colors[SEG_ROBOT] = (0, 0, 0), (90, 90, 90), (40, 40, 160)
    colors.flags.writeable = False
    return colors


def colorize(mask: np.ndarray) -> np.ndarray:
    """RGB (H, W, 3) uint8 of an id mask in the colours of :func:`palette`."""
    return palette()[mask.astype(np.int64) % 256]


def contact_sheet(root: str | Path, out: str | Path, pairs: int = 6, view: str | None = None) -> Path:
    """Write a PNG of the first ``pairs`` pairs of ``root`` seen from ``view`` (default: the first view)."""
    check_image_path(out)
    ds = PairDataset(root, "all")
    views = list(ds.manifest["generation"]["views"])
    if view is not None and view not in views:
        raise ConfigError(f"view {view!r} is not in this dataset; it has {', '.join(views)}")
    v = views.index(view) if view is not None else 0
    rows = []
    for i in range(min(pairs, int(ds.manifest["generation"]["pairs"]))):
        p = ds.pair(i)
        rows.append(
            np.concatenate(
                [p["rgb"][0, v], colorize(p["semantic"][0, v]), p["rgb"][1, v], colorize(p["semantic"][1, v])], axis=1
            )
        )
    sheet = np.concatenate(rows, axis=0)
    return write_image(out, sheet)
