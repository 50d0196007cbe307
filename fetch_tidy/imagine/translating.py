"""The translating imaginer, the image-to-image baselines: messy RGB -> tidy RGB in one network
(``pix2pix``, ``cyclegan``); its tidy mask is the segmentation of the image it imagines, and it
ignores the objects it is told to imagine (it does not count)."""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy.typing as npt
import torch

from fetch_tidy.imagine.imaginer import ImaginedGoal, LearnedImaginer
from fetch_tidy.imagine.imaginers import ImaginerEntry, ImaginerRequest
from fetch_tidy.imagine.networks.tensors import class_ids
from fetch_tidy.imagine.weights import load_weights
from fetch_tidy.scene.tidy import DEFAULT_STYLE


class TranslatingImaginer(LearnedImaginer):
    """Imagines the tidy table's RGB directly from the camera image.

    Args:
        name: its registered name; its weights file is ``NAME.pt`` and ``fetch-tidy train NAME`` teaches it.
        weights, style, device, counter, goal_size: as :class:`~fetch_tidy.imagine.arranging.ArrangingImaginer`
            (the goal mask is the segmenter's class ids of the imagined image, resized to ``goal_size``).
    """

    def __init__(
        self,
        name: str = "pix2pix",
        weights: str | Path | None = None,
        style: str = DEFAULT_STYLE,
        device: str | torch.device | None = None,
        counter: str = "learned",
        goal_size: tuple[int, int] | None = None,
    ) -> None:
        super().__init__(name, weights, style, device, counter, goal_size)
        self.stage = name
        self.translator, meta = load_weights(self.root / f"{name}.pt", "translator", self.device)
        self._learned_styles(self.translator, meta)

    @torch.no_grad()
    def imagine(self, rgb: npt.ArrayLike, style: str | None = None, found: Sequence[Any] | None = None) -> ImaginedGoal:
        """Imagine the tidy goal of one image (H, W, 3) or a batch (B, H, W, 3), uint8 RGB (``found`` is ignored)."""
        batch, x, single = self._inputs(rgb)
        _, sty = self._style_batch(style, len(batch))
        seg = self.segment(x)
        tidy_rgb = self.translator(x, sty)
        tidy_mask = class_ids(self.segmenter(tidy_rgb), self.goal_size)
        out = ImaginedGoal(
            seg.to(torch.uint8).cpu().numpy(),
            tidy_mask.to(torch.uint8).cpu().numpy(),
            (tidy_rgb * 255).round().to(torch.uint8).permute(0, 2, 3, 1).cpu().numpy(),
        )
        return self._result(out, single)


def _make(name: str, request: ImaginerRequest) -> TranslatingImaginer:
    return TranslatingImaginer(name, request.weights, request.style, counter=request.counter, goal_size=request.size)


#: Its registrations (:data:`~fetch_tidy.imagine.imaginers.IMAGINERS`): its mask is no segmentation of its own.
PIX2PIX = ImaginerEntry(partial(_make, "pix2pix"), segments=False)
CYCLEGAN = ImaginerEntry(partial(_make, "cyclegan"), segments=False)
