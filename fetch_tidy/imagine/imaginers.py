"""The goal imaginers, by name: one registration each.

The CLI (``--imaginer``), the imagined-goal agent, the demo, ``evaluate imagine`` and the
benchmark scripts make imaginers only through :func:`make_imaginer`. A new imaginer is one
file defining a class that satisfies :class:`Imaginer` and an :class:`ImaginerEntry`, plus
one line below (its ``"module:attribute"`` path), or an entry point of the group
``fetch_tidy.imaginers`` in another package (see :mod:`fetch_tidy.plugins`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy.typing as npt

from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.counters import ObjectCounter
from fetch_tidy.plugins import Registry
from fetch_tidy.scene.tidy import DEFAULT_STYLE


class Imaginer(Protocol):
    """What every imaginer gives (what the agent, ``imagine`` and ``evaluate imagine`` use).

    Attributes:
        size: (width, height) of the images its models see (larger ones of that aspect are resized).
        object_area: class id -> typical area (pixels at ``size``) of one object of it.
        counter: how it counts a mask's objects (:mod:`fetch_tidy.imagine.counters`).
    """

    @property
    def size(self) -> tuple[int, int]: ...

    @property
    def object_area(self) -> Mapping[int, float]: ...

    @property
    def counter(self) -> ObjectCounter: ...

    def imagine(self, rgb: npt.ArrayLike, style: str | None = None, found: Sequence[Any] | None = None) -> Any:
        """The tidy goal (an :class:`~fetch_tidy.imagine.imaginer.ImaginedGoal`) of one image or a batch."""
        ...

    def can_imagine(self, style: str) -> bool:
        """Whether it can imagine tidy style ``style``."""
        ...

    def segment_rgb(self, rgb: npt.ArrayLike) -> npt.NDArray[Any]:
        """The semantic mask of one image or a batch, at ``size``."""
        ...

    def close(self) -> None:
        """Free what it holds."""
        ...


@dataclass(frozen=True)
class ImaginerRequest:
    """What an imaginer is made for.

    Attributes:
        weights: folder of weights files (None: the shipped ones).
        style: the tidy style asked for by default.
        env: settings of the env whose tables it imagines (object set, YCB folder, ...); the rule
            imaginer draws with the same object models.
        view: camera of the images it is given.
        size: (width, height) of the goal's mask (the rule imaginer draws at it; a learned one
            resizes its class scores to it); None: the size the segmenter learned.
        max_objects: most objects on a table.
        counter: how objects are counted: ``learned`` (the instance stage) or ``components``
            (connected components, the baseline); see :mod:`fetch_tidy.imagine.counters`.
    """

    weights: str | Path | None = None
    style: str = DEFAULT_STYLE
    env: dict[str, Any] = field(default_factory=dict)
    view: str = "top"
    size: tuple[int, int] | None = None
    max_objects: int = 8
    counter: str = "learned"


@dataclass(frozen=True)
class ImaginerEntry:
    """How to make one imaginer.

    Attributes:
        make: the imaginer (an :class:`Imaginer`) made for a request.
        styles: the tidy styles it can imagine (None: any the env knows, or what its weights say).
        segments: whether its goal's ``semantic_mask`` is part of how it imagines (False for the
            image-to-image baselines): ``evaluate imagine`` scores its segmentation and shows its
            masks only then.
    """

    make: Callable[[ImaginerRequest], Imaginer]
    styles: tuple[str, ...] | None = None
    segments: bool = True


IMAGINERS: Registry[ImaginerEntry] = Registry("imaginer", group="fetch_tidy.imaginers", entry_type=ImaginerEntry)
IMAGINERS.register("rule", "fetch_tidy.envs.tidy_drawer:RULE")  # draws with the env's own object models
IMAGINERS.register("ours", "fetch_tidy.imagine.arranging:OURS")
IMAGINERS.register("no_latent", "fetch_tidy.imagine.arranging:NO_LATENT")
IMAGINERS.register("pix2pix", "fetch_tidy.imagine.translating:PIX2PIX")
IMAGINERS.register("cyclegan", "fetch_tidy.imagine.translating:CYCLEGAN")


def make_imaginer(name: str, request: ImaginerRequest | None = None) -> Any:
    """The imaginer ``name`` made for ``request`` (default: the shipped weights, the default style);
    a style it cannot imagine is a clear error."""
    request = request or ImaginerRequest()
    entry = IMAGINERS.get(name)
    if entry.styles is not None and request.style not in entry.styles:
        raise ConfigError(f"style={request.style!r}: the {name} imaginer knows {', '.join(entry.styles)}")
    return entry.make(request)
