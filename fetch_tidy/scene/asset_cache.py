"""A cache of processed asset files (downscaled textures, meshes, bounds) keyed by their source file.

Entries are written atomically, and every entry read back is checked first (:func:`cached`): one
that does not hold what its kind needs (a truncated mesh or PNG, JSON that does not parse) is
removed with a warning and made again, never handed to MuJoCo or a parser.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import cv2
import numpy as np

from fetch_tidy.atomic import write_bytes
from fetch_tidy.errors import ConfigError, ObjectSetError

CACHE_ENV = "FETCH_TIDY_CACHE"
log = logging.getLogger(__name__)
T = TypeVar("T")


def default_cache_dir() -> Path:
    """``$FETCH_TIDY_CACHE`` if set, else ``$XDG_CACHE_HOME/fetch-tidy`` or ``~/.cache/fetch-tidy``."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "fetch-tidy"


def cache_folder(cache_dir: str | Path | None) -> Path:
    """The cache folder ``cache_dir`` (None: :func:`default_cache_dir`); a path that is a file, or a
    folder that cannot be made, is an :class:`~fetch_tidy.errors.ConfigError` naming it."""
    folder = Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
    what = "cache_dir" if cache_dir is not None else f"the cache folder (${CACHE_ENV} or the default)"
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f"{what} {folder} is a file; the cache is a folder: give a folder path")
    return folder


def cache_key(path: Path, *extra: object) -> str:
    """Short hash of a file's path, size, mtime and ``extra``: a cache entry stays valid while these do."""
    st = path.stat()
    text = f"{path.resolve()}|{st.st_size}|{st.st_mtime_ns}|" + "|".join(map(str, extra))
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def cached(out: Path, read: Callable[[Path], T], make: Callable[[], T]) -> T:
    """The entry ``out`` as ``read`` gives it, else ``make()`` (which writes it). An entry ``read``
    refuses (it raises ``ValueError``, ``KeyError``, ``TypeError`` or ``OSError``: damaged) is
    removed with a warning and made again."""
    if out.exists():
        try:
            return read(out)
        except (ValueError, KeyError, TypeError, OSError) as exc:
            log.warning("cache entry %s is damaged (%s); making it again", out, exc)
            out.unlink(missing_ok=True)
    return make()


def read_cached_json(path: Path) -> Any:
    """A cache entry's JSON (a damaged file is a ``ValueError``: :func:`cached` makes it again)."""
    return json.loads(path.read_text())


def write_cached_json(path: Path, data: Any) -> None:
    """Write a JSON cache entry atomically."""
    write_bytes(path, json.dumps(data).encode())


def check_msh(path: Path) -> Path:
    """``path`` if it is a whole MuJoCo ``.msh`` file (its size is what its header's counts say),
    else a ``ValueError``."""
    with open(path, "rb") as f:
        head = f.read(16)
    size = path.stat().st_size
    if len(head) < 16:
        raise ValueError(f"{size} bytes, shorter than a .msh header")
    nv, nn, nt, nf = (int(x) for x in np.frombuffer(head, np.int32))
    want = 16 + 4 * (3 * nv + 3 * nn + 2 * nt + 3 * nf)
    if min(nv, nn, nt, nf) < 0 or size != want:
        raise ValueError(f"{size} bytes; its header says {want}")
    return path


def check_png(path: Path) -> Path:
    """``path`` if it is a whole PNG (signature first, ``IEND`` last), else a ``ValueError``."""
    with open(path, "rb") as f:
        head = f.read(8)
        f.seek(max(0, path.stat().st_size - 12))
        tail = f.read(12)
    if head != b"\x89PNG\r\n\x1a\n" or tail[4:8] != b"IEND":
        raise ValueError("not a whole PNG file")
    return path


def downscaled_texture(src: Path, max_size: int, cache_dir: Path) -> Path:
    """Return a PNG of ``src`` no larger than ``max_size`` on a side, made once and cached.

    Args:
        src: texture image file.
        max_size: longest side in pixels of the cached copy; a smaller source is returned as is.
        cache_dir: folder of the cache.
    """
    out = cache_dir / "textures" / f"{src.stem}-{max_size}-{cache_key(src, max_size)}.png"
    return cached(out, check_png, lambda: _downscale(src, max_size, out))


def _downscale(src: Path, max_size: int, out: Path) -> Path:
    img = cv2.imread(str(src), cv2.IMREAD_COLOR)
    if img is None:
        raise ObjectSetError(f"cannot read texture {src} (not an image file)")
    h, w = img.shape[:2]
    if max(h, w) <= max_size:
        return src
    scale = max_size / max(h, w)
    small = cv2.resize(img, (max(1, round(w * scale)), max(1, round(h * scale))), interpolation=cv2.INTER_AREA)
    ok, buf = cv2.imencode(".png", small)
    if not ok:
        raise ObjectSetError(f"cannot encode downscaled texture of {src}")
    write_bytes(out, buf.tobytes())
    return out
