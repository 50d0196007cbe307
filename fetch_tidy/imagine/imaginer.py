"""What the goal imaginers share: the goal they return, the segmenter every one of them holds, and
the learned ones' weights-given styles.

The imaginers themselves are one class each (:mod:`~fetch_tidy.imagine.arranging`: segment,
arrange, paint; :mod:`~fetch_tidy.imagine.translating`: image-to-image baselines;
:mod:`~fetch_tidy.imagine.rule_based`: the tidy rule drawn), made by name through
:func:`fetch_tidy.imagine.imaginers.make_imaginer`. The learned ones run the shipped (or given)
weights on CPU by default, a GPU when one is present. The models see the ``top`` camera at the
training size (128x96); other sizes of the same aspect ratio are resized to it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
import torch

from fetch_tidy import checks
from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.counters import Centre, ObjectCounter, make_counter
from fetch_tidy.imagine.networks.tensors import style_index
from fetch_tidy.imagine.weights import SHIPPED, load_weights
from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT
from fetch_tidy.scene.tidy import DEFAULT_STYLE


@dataclass
class ImaginedGoal:
    """What a goal imaginer returns, with the input's leading batch dimension (or none).

    Attributes:
        semantic_mask: segmentation of the input image (..., H, W) uint8 class ids.
        tidy_mask: the imagined tidy scene's semantic mask (..., H, W) uint8.
        tidy_rgb: the imagined tidy scene (..., H, W, 3) uint8.
        headings: class name -> the heading (yaw on the table, radians, modulo pi) the style's
            examples gave it, for the classes they agreed on (a learned arranger's line packing;
            empty for any other imaginer): a reader of the mask takes it where a few pixels
            cannot tell a nearly square box from a quarter turn of it.
    """

    semantic_mask: npt.NDArray[np.uint8]
    tidy_mask: npt.NDArray[np.uint8]
    tidy_rgb: npt.NDArray[np.uint8]
    headings: dict[str, float] = field(default_factory=dict)


def default_device() -> torch.device:
    """A GPU when torch sees one, else the CPU."""
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def as_batch(rgb: npt.ArrayLike, size: tuple[int, int]) -> tuple[npt.NDArray[np.uint8], bool]:
    """(B, H, W, 3) uint8 images at ``size`` (width, height) from one image or a batch; and whether
    the input was a single image. Raises :class:`ConfigError` on anything else."""
    arr = np.asarray(rgb)
    single = arr.ndim == 3
    if single:
        arr = arr[None]
    if arr.ndim != 4 or arr.shape[-1] != 3 or arr.dtype != np.uint8:
        raise ConfigError(f"rgb must be uint8 (H, W, 3) or (B, H, W, 3); got {arr.dtype} {arr.shape}")
    w, h = size
    if arr.shape[1:3] != (h, w):
        if abs(arr.shape[2] / arr.shape[1] - w / h) > 1e-3:
            raise ConfigError(
                f"images are {arr.shape[2]}x{arr.shape[1]}; the models take {w}x{h} "
                "or a larger image of that aspect ratio"
            )
        arr = np.stack([cv2.resize(a, (w, h), interpolation=cv2.INTER_AREA) for a in arr])
    return arr, single


class SegmentingImaginer:
    """What every imaginer here shares: the segmenter of a weights folder (with the image size it
    learned and the typical object areas), the object counter, a default style, a device, and
    turning the user's images into a batch tensor and the result back.

    Args:
        weights: folder of weights files (default: the shipped ones).
        style: default tidy style.
        device: torch device (default: a GPU when present, else the CPU).
        counter: how objects are counted (:data:`~fetch_tidy.imagine.counters.COUNTERS`):
            ``learned``, the instance stage (``instances.pt``), or ``components``.
    """

    def __init__(
        self,
        weights: str | Path | None = None,
        style: str = DEFAULT_STYLE,
        device: str | torch.device | None = None,
        counter: str = "learned",
    ) -> None:
        style_index(style)
        self.style = style
        self.device = torch.device(device) if device is not None else default_device()
        self.root = Path(weights) if weights is not None else SHIPPED
        self.segmenter, meta = load_weights(self.root / "segment.pt", "segmenter", self.device)
        self.size: tuple[int, int] = tuple(meta.get("size", (128, 96)))
        self.object_area: dict[int, float] = dict(meta.get("object_area_px") or {})
        self.counter: ObjectCounter = make_counter(counter, self.root, self.object_area)

    def close(self) -> None:
        """Free what the imaginer holds beyond its networks (nothing here; the rule imaginer's drawing)."""

    def can_imagine(self, style: str) -> bool:
        """Whether this imaginer can imagine tidy style ``style``."""
        raise NotImplementedError

    def segment(self, rgb: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) [0, 1] images -> (B, H, W) class ids."""
        return self.segmenter(rgb).argmax(1)

    @torch.no_grad()
    def segment_rgb(self, rgb: npt.ArrayLike) -> npt.NDArray[np.uint8]:
        """Semantic mask (H, W) uint8 (or a batch) of uint8 RGB image(s), at the model's size."""
        _, x, single = self._inputs(rgb)
        seg = self.segment(x).to(torch.uint8).cpu().numpy()
        return seg[0] if single else seg

    def _found(self, seg: npt.NDArray[np.integer], found: Sequence[Any] | None, single: bool) -> list[list[Centre]]:
        """The objects of each mask of the batch ``seg``: the ``found`` the caller gave (one image:
        its list; a batch: a list per image) or, without them, the counter's centres."""
        if found is None:
            return self.counter.centres(seg)
        per_image = [found] if single else list(found)
        if len(per_image) != len(seg):
            raise ConfigError(f"found objects for {len(per_image)} images; the batch holds {len(seg)}")
        h, w = seg.shape[-2:]
        ids = range(SEG_FIRST_OBJECT, SEG_FIRST_OBJECT + len(OBJECT_NAMES))
        out = []
        for objects in per_image:
            rows = [tuple(o) for o in objects]
            if any(len(r) != 3 for r in rows):
                raise ConfigError("found objects are (class id, x, y) pixels at the model's image size")
            for c, x, y in rows:
                if int(c) not in ids or not (0 <= float(x) <= w - 1 and 0 <= float(y) <= h - 1):
                    raise ConfigError(
                        f"found object ({c}, {x}, {y}): class ids are {ids.start}-{ids.stop - 1} (the objects of "
                        f"fetch_tidy.scene.catalog), x in 0-{w - 1} and y in 0-{h - 1} (pixels at the model's {w}x{h})"
                    )
            out.append([(int(c), float(x), float(y)) for c, x, y in rows])
        return out

    def _inputs(self, rgb: npt.ArrayLike) -> tuple[npt.NDArray[np.uint8], torch.Tensor, bool]:
        """(uint8 batch, float batch tensor in [0, 1] on the device, whether one image was given)."""
        batch, single = as_batch(rgb, self.size)
        x = torch.from_numpy(batch).to(self.device).permute(0, 3, 1, 2).float() / 255
        return batch, x, single

    @staticmethod
    def _result(goal: ImaginedGoal, single: bool) -> ImaginedGoal:
        if single:
            return ImaginedGoal(goal.semantic_mask[0], goal.tidy_mask[0], goal.tidy_rgb[0], goal.headings)
        return goal


#: Largest goal size a learned imaginer gives, as a multiple of its model's image size (per side).
MAX_GOAL_SCALE = 16


class LearnedImaginer(SegmentingImaginer):
    """A segmenting imaginer whose next stages are networks of a weights folder: the tidy styles
    it can imagine are those its weights file says it learned, and its goal mask may be asked at a
    larger size than the model's.

    Args:
        name: its registered name, for messages.
        weights, style, device, counter: as :class:`SegmentingImaginer`.
        goal_size: (width, height) of the tidy mask it gives (at most :data:`MAX_GOAL_SCALE` times
            the model's size per side); None: the model's size.
    """

    #: The ``fetch-tidy train`` stage that teaches its styles (for messages).
    stage = "arrange"

    def __init__(
        self,
        name: str,
        weights: str | Path | None = None,
        style: str = DEFAULT_STYLE,
        device: str | torch.device | None = None,
        counter: str = "learned",
        goal_size: tuple[int, int] | None = None,
    ) -> None:
        super().__init__(weights, style, device, counter)
        self.name = name
        if goal_size is not None:
            most = (MAX_GOAL_SCALE * self.size[0], MAX_GOAL_SCALE * self.size[1])
            goal_size = checks.size("goal_size", goal_size, most)
        self.goal_size = goal_size
        self.style_inputs: tuple[str, ...] = ()
        self.styles: tuple[str, ...] = ()

    def _learned_styles(self, styled: Any, meta: dict[str, Any]) -> None:
        """Take the styles of network ``styled`` and its weights file's ``meta``; refuse the default
        style if they do not hold it."""
        #: The style inputs of the network, in the order of their indices.
        self.style_inputs = tuple(styled.style_names)
        learned = set(meta.get("styles") or self.style_inputs)
        #: The tidy styles it can be asked for: those its training data held (a network has an input
        #: for every style the env knew when it was trained, learned or not).
        self.styles = tuple(s for s in self.style_inputs if s in learned)
        self._check_style(self.style)

    def can_imagine(self, style: str) -> bool:
        return style in self.styles

    def _check_style(self, style: str) -> None:
        """Refuse a style its weights did not learn, saying which they did and what else to do."""
        style_index(style)  # a style the env does not know at all
        if style not in self.styles:
            raise ConfigError(
                f"style {style!r}: the {self.name} imaginer's weights ({self.root}) learned "
                f"{', '.join(self.styles)}; teach it from example pairs (fetch-tidy train {self.stage} "
                "--resume-from shipped --data DIR) or use the rule imaginer (--imaginer rule)"
            )

    def _style_batch(self, style: str | None, n: int) -> tuple[int, torch.Tensor]:
        """The index of ``style`` (None: the default) among the network's style inputs, and a batch of it."""
        style = style or self.style
        self._check_style(style)
        index = style_index(style, self.style_inputs)
        return index, torch.full((n,), index, dtype=torch.long, device=self.device)
