"""A cache of processed asset files (downscaled textures, mesh bounds) keyed by their source."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import cv2
import numpy as np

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


def _atomic_write_bytes(target: Path, data: bytes) -> None:
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_suffix(target.suffix + f".tmp{os.getpid()}")
    tmp.write_bytes(data)
    os.replace(tmp, target)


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
    _atomic_write_bytes(out, buf.tobytes())
    return out


def read_msh_vertices(path: Path) -> np.ndarray:
    """Vertices (n, 3) of a MuJoCo binary ``.msh`` file."""
    raw = path.read_bytes()
    if len(raw) < 16:
        raise ObjectSetError(f"{path} is not a MuJoCo .msh file (too short)")
    nv = int(np.frombuffer(raw[:16], np.int32)[0])
    if nv <= 0 or 16 + 12 * nv > len(raw):
        raise ObjectSetError(f"{path} is not a MuJoCo .msh file (bad header)")
    return np.frombuffer(raw[16 : 16 + 12 * nv], np.float32).reshape(-1, 3).astype(np.float64)


def read_obj_vertices(path: Path) -> np.ndarray:
    """Vertices (n, 3) of a Wavefront ``.obj`` file (``v`` lines only)."""
    rows = []
    with path.open("r", errors="replace") as fh:
        for line in fh:
            if line.startswith("v "):
                rows.append(line.split()[1:4])
    if not rows:
        raise ObjectSetError(f"{path} holds no vertices (not a Wavefront .obj mesh)")
    try:
        return np.asarray(rows, dtype=np.float64)
    except ValueError as exc:
        raise ObjectSetError(f"{path}: malformed vertex line ({exc})") from None


def mesh_bounds(path: Path, cache_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned (min, max) corners of a mesh's vertices, metres; cached per file."""
    out = cache_dir / "bounds" / f"{path.stem}-{cache_key(path)}.json"
    if out.exists():
        d = json.loads(out.read_text())
        return np.asarray(d["min"]), np.asarray(d["max"])
    v = read_msh_vertices(path) if path.suffix == ".msh" else read_obj_vertices(path)
    lo, hi = v.min(0), v.max(0)
    _atomic_write_bytes(out, json.dumps({"min": lo.tolist(), "max": hi.tolist()}).encode())
    return lo, hi
