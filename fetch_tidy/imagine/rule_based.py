"""The rule-based imaginer: segment, count objects per class, apply the tidy rule, draw the result.

It shows what learning adds and where it loses: with a correct count it gives the tidy rule's
scene exactly, and it cannot imagine any arrangement but the rule's. Counting is the imaginer's
counter (:mod:`fetch_tidy.imagine.counters`: the learned instance stage, or connected components
as the baseline). Drawing is done by a ``draw`` callable, e.g. a
renderer of the scene with those objects at their tidy spots (the command line uses the env's).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import torch

from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.imaginer import ImaginedGoal, SegmentingImaginer
from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT
from fetch_tidy.scene.tidy import DEFAULT_STYLE, STYLES, reads_scene

#: draw(object names, tidy style) -> (semantic mask (H, W) uint8, RGB (H, W, 3) uint8) of the tidy scene.
Drawer = Callable[[list[str], str], tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]]]


def names_of(counts: dict[int, int], max_objects: int) -> list[str]:
    """Object names from per-class counts (class ids of the segmentation), at most ``max_objects``."""
    names = [OBJECT_NAMES[c - SEG_FIRST_OBJECT] for c in sorted(counts) for _ in range(counts[c])]
    return names[:max_objects]


class RuleImaginer(SegmentingImaginer):
    """Segment with the learned segmenter, count, and draw the tidy rule's scene.

    Args:
        draw: renders a tidy scene of given objects (see :data:`Drawer`).
        weights: folder holding ``segment.pt`` (default: the shipped weights).
        style: default tidy style.
        max_objects: most objects a scene can hold (extra counted objects are dropped).
        device: torch device (default: a GPU when present, else the CPU).
        counter: how objects are counted (see :class:`~fetch_tidy.imagine.imaginer.SegmentingImaginer`).
    """

    method = "rule"

    def __init__(
        self,
        draw: Drawer,
        weights: str | Path | None = None,
        style: str = DEFAULT_STYLE,
        max_objects: int = 8,
        device: str | torch.device | None = None,
        counter: str = "learned",
    ) -> None:
        _no_scene_style(style)
        super().__init__(weights, style, device, counter)
        self.draw = draw
        self.max_objects = max_objects

    def close(self) -> None:
        """Close the drawing (its envs), if it can be closed."""
        close = getattr(self.draw, "close", None)
        if close is not None:
            close()

    def can_imagine(self, style: str) -> bool:
        return _draws(style)

    @torch.no_grad()
    def imagine(self, rgb: npt.ArrayLike, style: str | None = None, found: Sequence[Any] | None = None) -> ImaginedGoal:
        """Imagine the tidy goal of one image or a batch (see
        :meth:`~fetch_tidy.imagine.arranging.ArrangingImaginer.imagine`; ``found`` as there: the
        objects to draw, instead of the ones counted)."""
        _no_scene_style(style or self.style)
        batch, x, single = self._inputs(rgb)
        seg = self.segment(x).to(torch.uint8).cpu().numpy()
        masks: list[npt.NDArray[np.uint8]] = []
        rgbs: list[npt.NDArray[np.uint8]] = []
        for s, objects in zip(seg, self._found(seg, found, single), strict=True):
            names = names_of(Counter(c for c, _, _ in objects), self.max_objects)
            if names:
                m, im = self.draw(names, style or self.style)
            else:  # nothing recognised: the table stays as it is
                m, im = s, batch[len(masks)]
            masks.append(m)
            rgbs.append(im)
        return self._result(
            ImaginedGoal(seg, np.stack(masks).astype(np.uint8), np.stack(rgbs).astype(np.uint8)), single
        )


def _draws(style: str) -> bool:
    """Whether the rule imaginer can draw ``style``: it counts objects, not where they stand."""
    return style in STYLES.names() and not reads_scene(style)


def _no_scene_style(style: str) -> None:
    """Refuse a style that reads the scene (an unknown one is refused later, with the styles listed)."""
    if style in STYLES.names() and not _draws(style):
        styles = ", ".join(n for n in STYLES.names() if _draws(n))
        raise ConfigError(
            f"tidy style={style!r} lays objects out by where they stand, which the rule imaginer does not read "
            f"(it counts them); it draws {styles}"
        )
