"""A cache of processed asset files (downscaled textures, meshes) keyed by their source file."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import cv2

from fetch_tidy.atomic import write_bytes
from fetch_tidy.errors import ObjectSetError

CACHE_ENV = "FETCH_TIDY_CACHE"


def default_cache_dir() -> Path:
    """``$FETCH_TIDY_CACHE`` if set, else ``$XDG_CACHE_HOME/fetch-tidy`` or ``~/.cache/fetch-tidy``."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "fetch-tidy"


def cache_key(path: Path, *extra: object) -> str:
    """Short hash of a file's path, size, mtime and ``extra``: a cache entry stays valid while these do."""
    st = path.stat()
    text = f"{path.resolve()}|{st.st_size}|{st.st_mtime_ns}|" + "|".join(map(str, extra))
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def downscaled_texture(src: Path, max_size: int, cache_dir: Path) -> Path:
    """Return a PNG of ``src`` no larger than ``max_size`` on a side, made once and cached.

    Args:
        src: texture image file.
        max_size: longest side in pixels of the cached copy; a smaller source is returned as is.
        cache_dir: folder of the cache.
    """
    out = cache_dir / "textures" / f"{src.stem}-{max_size}-{cache_key(src, max_size)}.png"
    if out.exists():
        return out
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
