"""Write frames to an MP4 file (H.264 through imageio-ffmpeg's bundled ffmpeg)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import imageio.v2 as imageio
import numpy as np
import numpy.typing as npt

from fetch_tidy.atomic import atomic_path, write_failed
from fetch_tidy.errors import ConfigError


def write_mp4(frames: Iterable[npt.NDArray[np.uint8]], path: str | Path, fps: float) -> int:
    """Write RGB frames (H, W, 3) uint8 to ``path``; return the number of frames written.

    The file appears at ``path`` only once complete: an interrupted run leaves the old file (or none),
    never a truncated one. Width and height should be multiples of 16 for H.264; others are padded
    by ffmpeg's scaler.

    Raises:
        ConfigError: ``path`` does not end in ``.mp4``.
        OSError: the video could not be written whole (a full disk: ``ENOSPC``); the old file stays.
    """
    path = check_video_path(path)
    n = 0
    writer: Any
    with atomic_path(path) as tmp:
        writer = imageio.get_writer(str(tmp), fps=fps, codec="libx264", quality=7, macro_block_size=16)
        try:
            for frame in frames:
                writer.append_data(np.asarray(frame, dtype=np.uint8))
                n += 1
        except OSError as exc:  # ffmpeg's pipe broke: it stopped writing
            raise write_failed(path, "ffmpeg", exc) from None
        finally:
            # Closed on errors too (imageio's context manager does not), so that ffmpeg has ended
            # before the temporary file is removed and cannot write it again later.
            try:
                writer.close()
            except OSError as exc:
                raise write_failed(path, "ffmpeg", exc) from None
        problem = mp4_problem(tmp)
        if problem is not None:  # ffmpeg ends quietly when it cannot write (a full disk): no index
            raise write_failed(path, "the video", problem)
    return n


def mp4_problem(path: str | Path) -> str | None:
    """What makes ``path`` no whole MP4 (its top-level boxes do not fill the file, or it has no
    ``moov`` index or no ``mdat`` media), or None."""
    end = Path(path).stat().st_size
    boxes: set[bytes] = set()
    at = 0
    with open(path, "rb") as f:
        while at + 8 <= end:
            f.seek(at)
            head = f.read(16)
            size, kind = int.from_bytes(head[:4], "big"), head[4:8]
            if size == 1 and len(head) == 16:  # a 64-bit size follows
                size = int.from_bytes(head[8:16], "big")
            if size < 8 or at + size > end:
                return f"a {kind!r} box runs past the end of the file at byte {at}"
            boxes.add(kind)
            at += size
    if at != end:
        return "the file ends inside a box header"
    missing = [k.decode() for k in (b"ftyp", b"moov", b"mdat") if k not in boxes]
    return f"no {', '.join(missing)} box" if missing else None


def check_video_path(path: str | Path) -> Path:
    """``path`` as a Path, or a :class:`ConfigError` when it does not end in ``.mp4``."""
    path = Path(path)
    if path.suffix.lower() != ".mp4":
        raise ConfigError(f"{path}: videos are written as MP4; give a path ending in .mp4")
    return path


def read_mp4_frames(path: str | Path) -> int:
    """Decode ``path`` and return how many frames it holds."""
    reader: Any
    with imageio.get_reader(str(path)) as reader:
        return sum(1 for _ in reader)
