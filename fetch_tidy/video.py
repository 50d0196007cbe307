"""Write frames to an MP4 file (H.264 through imageio-ffmpeg's bundled ffmpeg)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import imageio.v2 as imageio
import numpy as np
import numpy.typing as npt


def write_mp4(frames: Iterable[npt.NDArray[np.uint8]], path: str | Path, fps: float) -> int:
    """Write RGB frames (H, W, 3) uint8 to ``path``; return the number of frames written.

    Width and height should be multiples of 16 for H.264; others are padded by ffmpeg's scaler.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = 0
    writer: Any
    with imageio.get_writer(str(path), fps=fps, codec="libx264", quality=7, macro_block_size=16) as writer:
        for frame in frames:
            writer.append_data(np.asarray(frame, dtype=np.uint8))
            n += 1
    return n


def read_mp4_frames(path: str | Path) -> int:
    """Decode ``path`` and return how many frames it holds."""
    reader: Any
    with imageio.get_reader(str(path)) as reader:
        return sum(1 for _ in reader)
