"""The arranging imaginer: segment the camera image, arrange its objects (the learned arranger's
tidy mask), paint the tidy table (the swapping autoencoder's texture).

Two registrations share it: ``ours`` (the arranger trained with the structural loss,
``arrange.pt``) and ``no_latent`` (trained without it, ``arrange_no_latent.pt``).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy.typing as npt
import torch

from fetch_tidy.imagine.imaginer import ImaginedGoal, LearnedImaginer
from fetch_tidy.imagine.imaginers import ImaginerEntry, ImaginerRequest
from fetch_tidy.imagine.networks.arranger import Arranger
from fetch_tidy.imagine.weights import load_weights
from fetch_tidy.scene.tidy import DEFAULT_STYLE


class ArrangingImaginer(LearnedImaginer):
    """Imagines the tidy table with a learned arranger and texture restorer.

    Args:
        name: its registered name (``ours``, ``no_latent``), for messages.
        weights: folder of weights files (default: the shipped ones).
        style: default tidy style, one its weights learned (``styles``).
        device: torch device (default: a GPU when present, else the CPU).
        counter: how the input's objects are counted (see :class:`~fetch_tidy.imagine.imaginer.SegmentingImaginer`).
        goal_size: (width, height) of the tidy mask it gives: the class scores are resized
            (bilinear) to it before each pixel's class is picked, so that a reader of the goal sees
            edges between the model's pixels (at 128x96 a flat box is some 6 pixels across, too few
            to tell its heading from a quarter turn); None: the model's size. The semantic mask
            and the tidy RGB stay at the model's size.
        arrangement: the arranger's weights file in ``weights``.
    """

    def __init__(
        self,
        name: str = "ours",
        weights: str | Path | None = None,
        style: str = DEFAULT_STYLE,
        device: str | torch.device | None = None,
        counter: str = "learned",
        goal_size: tuple[int, int] | None = None,
        arrangement: str = "arrange.pt",
    ) -> None:
        super().__init__(name, weights, style, device, counter, goal_size)
        arranger, meta = load_weights(self.root / arrangement, "arranger", self.device)
        assert isinstance(arranger, Arranger)
        self.arranger: Arranger = arranger
        self.texture, _ = load_weights(self.root / "texture.pt", "texture", self.device)
        self._learned_styles(self.arranger, meta)

    @torch.no_grad()
    def imagine(self, rgb: npt.ArrayLike, style: str | None = None, found: Sequence[Any] | None = None) -> ImaginedGoal:
        """Imagine the tidy goal of one image (H, W, 3) or a batch (B, H, W, 3), uint8 RGB.

        ``found``: the objects to imagine the goal of, (class id, x, y) pixels at the model's size
        (one image: its list; a batch: a list per image), e.g. the counter's centres held to what a
        robot read with depth (:func:`~fetch_tidy.imagine.counters.held_to`); default: the
        counter's."""
        batch, x, single = self._inputs(rgb)
        index, sty = self._style_batch(style, len(batch))
        seg = self.segment(x)
        scores, placed = self.arranger.draw(seg, sty, self._found(seg.cpu().numpy(), found, single))
        tidy_mask = self.arranger.tidy_mask(scores, placed)
        tidy_rgb = self.texture(tidy_mask, x)  # painted at the model's size
        if self.goal_size is not None and self.goal_size != self.size:
            tidy_mask = self.arranger.tidy_mask(scores, placed, self.goal_size)
        packing = getattr(self.arranger, "packing", None)
        out = ImaginedGoal(
            seg.to(torch.uint8).cpu().numpy(),
            tidy_mask.to(torch.uint8).cpu().numpy(),
            (tidy_rgb * 255).round().to(torch.uint8).permute(0, 2, 3, 1).cpu().numpy(),
            packing.headings(index) if packing is not None else {},
        )
        return self._result(out, single)


def _make(name: str, arrangement: str, request: ImaginerRequest) -> ArrangingImaginer:
    return ArrangingImaginer(
        name, request.weights, request.style, counter=request.counter, goal_size=request.size, arrangement=arrangement
    )


#: Its registrations (:data:`~fetch_tidy.imagine.imaginers.IMAGINERS`); the weights file says which styles each learned.
OURS = ImaginerEntry(partial(_make, "ours", "arrange.pt"))
NO_LATENT = ImaginerEntry(partial(_make, "no_latent", "arrange_no_latent.pt"))
