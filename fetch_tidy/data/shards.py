"""On-disk format of the paired dataset: a manifest plus numbered ``.npz`` shards, written atomically.

Layout of a dataset folder::

    manifest.json          generation parameters, object set, package version, views, shards done
    shard-00000.npz        pairs 0 .. P-1 (P = pairs per shard), arrays stacked on axis 0
    shard-00001.npz        ...

Why ``.npz``: NumPy's own container, readable without this package, compressed (masks and
depth compress well), one file per shard so a reader streams shard by shard. A shard is
written to a temporary name and renamed into place, so a killed run leaves either a whole
shard or none; a rerun with the same parameters skips the shards that exist.

Arrays of a shard (K pairs, V views, H x W images, N = max objects; ``scene`` is 0 messy, 1 tidy):
``rgb`` (K, 2, V, H, W, 3) uint8; ``semantic`` / ``instance`` (K, 2, V, H, W) uint8 (ids as in
:mod:`fetch_tidy.scene.builder`); ``depth`` (K, 2, V, H, W) float16 metres; ``intrinsics``
(V, 3, 3); ``extrinsics`` (K, 2, V, 4, 4) world-to-camera (OpenCV); ``classes`` (K, N) int16,
-1 for padding; ``n_objects`` (K,); ``poses`` (K, 2, N, 7) world (x y z qw qx qy qz);
``poses_camera`` (K, 2, V, N, 4, 4) object-to-camera; ``pair_index`` and ``seed`` (K,).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from fetch_tidy.errors import ConfigError

MANIFEST = "manifest.json"
FORMAT_VERSION = 1


def shard_path(root: Path, index: int) -> Path:
    """Path of shard ``index`` under ``root``."""
    return root / f"shard-{index:05d}.npz"


def write_shard(root: Path, index: int, arrays: dict[str, np.ndarray]) -> Path:
    """Write one shard atomically (temporary file, then rename)."""
    final = shard_path(root, index)
    tmp = final.with_name(final.name + f".tmp-{os.getpid()}")
    with open(tmp, "wb") as f:
        np.savez_compressed(f, **arrays)  # type: ignore[arg-type]  # numpy stubs type the kwargs badly
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, final)
    return final


def read_shard(root: Path, index: int) -> dict[str, np.ndarray]:
    """All arrays of shard ``index``."""
    with np.load(shard_path(root, index)) as z:
        return {k: z[k] for k in z.files}


def write_manifest(root: Path, manifest: dict[str, Any]) -> None:
    """Write ``manifest.json`` atomically."""
    tmp = root / (MANIFEST + ".tmp")
    tmp.write_text(json.dumps(manifest, indent=1))
    os.replace(tmp, root / MANIFEST)


def read_manifest(root: str | Path) -> dict[str, Any]:
    """The manifest of the dataset in ``root``; a clear error when there is none."""
    path = Path(root) / MANIFEST
    if not path.is_file():
        raise ConfigError(f"{root} holds no dataset ({MANIFEST} missing); make one with `fetch-tidy data generate`")
    manifest: dict[str, Any] = json.loads(path.read_text())
    return manifest


def done_shards(root: Path, n_shards: int) -> list[int]:
    """Indices of the shards already written completely."""
    return [i for i in range(n_shards) if shard_path(root, i).is_file()]
