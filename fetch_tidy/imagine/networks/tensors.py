"""Tensor conventions shared by the networks, their training and inference: one-hot masks, style
planes, signed images. (Inference imports these, never the trainers.)"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch.nn import functional as F

from fetch_tidy import checks
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES
from fetch_tidy.scene.tidy import STYLES


def class_ids(logits: torch.Tensor, size: tuple[int, int] | None = None) -> torch.Tensor:
    """Each pixel's class (B, H, W) of class scores (B, C, H, W), resized (bilinear) to ``size``
    ((width, height); default theirs) before the class is picked."""
    if size is not None and size != (logits.shape[-1], logits.shape[-2]):
        logits = F.interpolate(logits, size=(size[1], size[0]), mode="bilinear", align_corners=False)
    return logits.argmax(1)


def one_hot(mask: torch.Tensor) -> torch.Tensor:
    """(B, H, W) class ids -> (B, C, H, W) float one-hot."""
    return F.one_hot(mask.clamp(0, NUM_SEG_CLASSES - 1), NUM_SEG_CLASSES).permute(0, 3, 1, 2).float()


def style_planes(style: torch.Tensor, h: int, w: int, n_styles: int | None = None) -> torch.Tensor:
    """(B,) tidy-style indices -> (B, n_styles, H, W) constant one-hot planes (default: one plane
    per registered style)."""
    n = len(STYLES.names()) if n_styles is None else n_styles
    return F.one_hot(style, n).float()[:, :, None, None].expand(-1, -1, h, w)


def style_index(style: str, styles: Sequence[str] | None = None) -> int:
    """Index of a tidy style name among ``styles`` (a network's own; default every registered style)."""
    known = STYLES.names() if styles is None else tuple(styles)
    checks.choice("tidy style", style, known)
    return list(known).index(style)


def to_signed(rgb: torch.Tensor) -> torch.Tensor:
    """[0, 1] images -> [-1, 1] (what the networks take and give)."""
    return rgb * 2 - 1


def to_unit(x: torch.Tensor) -> torch.Tensor:
    """[-1, 1] network output -> [0, 1] images."""
    return ((x + 1) / 2).clamp(0, 1)
