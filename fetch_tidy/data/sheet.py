"""Contact sheets of a paired dataset: messy RGB | messy mask | tidy RGB | tidy mask, one row per pair."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fetch_tidy.atomic import check_image_path, write_image
from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.errors import ConfigError


def colorize(mask: np.ndarray) -> np.ndarray:
    """RGB (H, W, 3) uint8 of an id mask: background black, each id its own fixed colour."""
    rng = np.random.default_rng(12345)
    palette = rng.integers(60, 256, (256, 3), dtype=np.uint8)
    palette[0] = 0
    return palette[mask.astype(np.int64) % 256]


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
