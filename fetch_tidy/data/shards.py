"""On-disk format of the paired dataset: a manifest plus numbered ``.npz`` shards, written atomically.

Layout of a dataset folder::

    manifest.json          generation parameters, object set, package version, views, shards done
    shard-00000.npz        pairs 0 .. P-1 (P = pairs per shard), arrays stacked on axis 0
    shard-00001.npz        ...

Why ``.npz``: NumPy's own container, readable without this package, compressed (masks and
depth compress well), one file per shard so a reader streams shard by shard. A shard is
written to a temporary name and renamed into place, so a killed run leaves either a whole
shard or none. The manifest records each shard's SHA-256; a rerun with the same parameters
keeps the shards that match it (or, without a record, that read completely) and makes the rest.

Arrays of a shard (K pairs, V views, H x W images, N = max objects; ``scene`` is 0 messy, 1 tidy):
``rgb`` (K, 2, V, H, W, 3) uint8; ``semantic`` / ``instance`` (K, 2, V, H, W) uint8 (ids as in
:mod:`fetch_tidy.scene.builder`); ``depth`` (K, 2, V, H, W) float16 metres; ``intrinsics``
(V, 3, 3); ``extrinsics`` (K, 2, V, 4, 4) world-to-camera (OpenCV); ``classes`` (K, N) int16,
-1 for padding; ``n_objects`` (K,); ``poses`` (K, 2, N, 7) world (x y z qw qx qy qz);
``poses_camera`` (K, 2, V, N, 4, 4) object-to-camera; ``pair_index`` and ``seed`` (K,).
"""

from __future__ import annotations

import os
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from fetch_tidy import checks
from fetch_tidy.atomic import atomic_path, file_sha256, read_json, write_json
from fetch_tidy.errors import ConfigError, StateFileError

MANIFEST = "manifest.json"
FORMAT_VERSION = 1
#: Arrays every shard holds (a file without them is not a shard of this format).
SHARD_ARRAYS = ("rgb", "semantic", "instance", "depth", "classes", "poses")


def shard_path(root: Path, index: int) -> Path:
    """Path of shard ``index`` under ``root``."""
    return root / f"shard-{index:05d}.npz"


def write_shard(root: Path, index: int, arrays: dict[str, np.ndarray]) -> str:
    """Write one shard atomically (temporary file, then rename); return its SHA-256 for the manifest."""
    final = shard_path(root, index)
    with atomic_path(final) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)  # type: ignore[arg-type]  # numpy stubs type the kwargs badly
            f.flush()
            os.fsync(f.fileno())
        digest = file_sha256(tmp)
    return digest


def read_shard(root: Path, index: int, sha256: str | None = None) -> dict[str, np.ndarray]:
    """All arrays of shard ``index``; with ``sha256`` (the manifest's record) the file must match it.

    Raises:
        StateFileError: the shard is damaged, is not a shard of this format (arrays missing), or
            does not match its record (replaced by another file); the message names it and how to
            make it again.
    """
    path = shard_path(root, index)
    again = "rerun `fetch-tidy data generate` with the same settings to make it again"
    if sha256 is not None and file_sha256(path) != sha256:
        raise StateFileError(
            f"shard {path} is damaged or replaced (its SHA-256 is not the one the manifest records); "
            f"delete it and {again}"
        )
    try:
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise StateFileError(f"shard {path} is damaged ({exc.__class__.__name__}: {exc}); {again}") from None
    missing = [k for k in SHARD_ARRAYS if k not in arrays]
    if missing:
        raise StateFileError(
            f"{path} is not a fetch-tidy shard (no {', '.join(missing)} arrays); delete it and {again}"
        )
    return arrays


def write_manifest(root: Path, manifest: dict[str, Any]) -> None:
    """Write ``manifest.json`` atomically."""
    write_json(root / MANIFEST, manifest)


def read_manifest(root: str | Path) -> dict[str, Any]:
    """The manifest of the dataset in ``root``; a clear error when there is none or it is damaged."""
    path = Path(root) / MANIFEST
    if not path.is_file():
        raise ConfigError(f"{root} holds no dataset ({MANIFEST} missing); make one with `fetch-tidy data generate`")
    manifest = read_json(
        path, f"delete {path} and rerun `fetch-tidy data generate` with the same settings (intact shards are kept)"
    )
    if not isinstance(manifest, dict) or not isinstance(manifest.get("generation"), dict):
        raise StateFileError(f"{path} is not a fetch-tidy dataset manifest; delete it and rerun data generate")
    try:
        _check_manifest(manifest)
    except ConfigError as exc:
        raise StateFileError(
            f"{path} is damaged ({exc}); delete it and rerun `fetch-tidy data generate` with the same settings"
        ) from None
    return manifest


def _check_manifest(manifest: dict[str, Any]) -> None:
    """The fields readers use, of the types they need (a :class:`ConfigError` naming the first that is not)."""
    gen = manifest["generation"]
    checks.integer("generation.pairs", gen.get("pairs"), 1)
    checks.integer("generation.shard_size", gen.get("shard_size"), 1)
    views = checks.sequence("generation.views", gen.get("views"), "['top']")
    if not views or not all(isinstance(v, str) for v in views):
        raise ConfigError(f"generation.views={gen.get('views')!r}; must be a list of camera names")
    checks.size("generation.size", gen.get("size"))
    if not isinstance(manifest.get("env", {}), dict):
        raise ConfigError(f"env={manifest.get('env')!r}; must be a mapping of env settings")
    if "complete" in manifest:
        checks.boolean("complete", manifest["complete"])
    hashes = manifest.get("shard_sha256", {})
    if not isinstance(hashes, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in hashes.items()):
        raise ConfigError(f"shard_sha256={hashes!r:.80}; must map shard numbers to SHA-256 digests")


def intact_shard(root: Path, index: int, recorded: str | None) -> str | None:
    """The SHA-256 of shard ``index`` when it is whole, else None (missing or damaged).

    With a ``recorded`` hash (the manifest's) the file must match it. Without one
    (a shard finished after the manifest was last written) the shard must read
    completely: every array decompresses, so every CRC checks.
    """
    path = shard_path(root, index)
    if not path.is_file():
        return None
    digest = file_sha256(path)
    if recorded is not None:
        return digest if digest == recorded else None
    try:
        read_shard(root, index)
    except StateFileError:
        return None
    return digest
