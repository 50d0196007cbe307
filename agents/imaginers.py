"""The goal imaginers, by name: one registration each, and the one place the rule imaginer's drawing is set up.

The CLI (``--imaginer``), the imagined-goal agent, the demo, ``evaluate imagine`` and the
benchmark scripts make imaginers only through :func:`make_imaginer`. A new imaginer is one
file defining an :class:`ImaginerEntry` plus one line below, or an entry point of the
group ``fetch_tidy.imaginers`` in another package (see :mod:`fetch_tidy.plugins`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fetch_tidy.errors import ConfigError
from fetch_tidy.plugins import Registry

#: Env settings the rule imaginer's drawing takes from the scene it imagines for (its object models).
DRAW_SETTINGS = (
    "object_set",
    "ycb_dir",
    "cache_dir",
    "texture_size",
    "mesh_faces",
    "table",
    "min_objects",
    "max_objects",
)


@dataclass(frozen=True)
class ImaginerRequest:
    """What an imaginer is made for.

    Attributes:
        weights: folder of weights files (None: the shipped ones).
        style: the tidy style asked for by default.
        env: settings of the env whose tables it imagines (object set, YCB folder, ...); the rule
            imaginer draws with the same object models (only :data:`DRAW_SETTINGS` are read).
        view: camera of the images it is given.
        size: (width, height) of the goal's mask (the rule imaginer draws at it; a learned one
            resizes its class scores to it); None: the size the segmenter learned.
        max_objects: most objects on a table.
        counter: how objects are counted: ``learned`` (the instance stage) or ``components``
            (connected components, the baseline); see :mod:`fetch_tidy.imagine.counters`.
    """

    weights: str | Path | None = None
    style: str = "rows"
    env: dict[str, Any] = field(default_factory=dict)
    view: str = "top"
    size: tuple[int, int] | None = None
    max_objects: int = 8
    counter: str = "learned"


@dataclass(frozen=True)
class ImaginerEntry:
    """How to make one imaginer: ``make(request)`` returns an object with ``imagine(rgb)``, ``size``,
    ``object_area``, ``counter``, ``can_imagine(style)``, ``segment_rgb(rgb)`` and ``close()``;
    ``styles`` are the tidy styles it can imagine (None: any the env knows, or what its weights say)."""

    make: Callable[[ImaginerRequest], Any]
    styles: tuple[str, ...] | None = None


def _check(entry: object) -> None:
    if not isinstance(entry, ImaginerEntry):
        raise ConfigError(f"an imaginer registration must be an ImaginerEntry, not {type(entry).__name__}")


def _rule(request: ImaginerRequest) -> Any:
    from fetch_tidy.envs.tidy_drawer import EnvDrawer
    from fetch_tidy.imagine.rule_based import RuleImaginer

    # The drawing is the robot's own simulation of a tidy table: its object models, no episode state.
    settings = {k: v for k, v in request.env.items() if k in DRAW_SETTINGS and v is not None}
    for key in ("ycb_dir", "cache_dir"):
        if key in settings:
            settings[key] = str(settings[key])
    drawer = EnvDrawer({**settings, "control": "joint", "arm_start": "tucked"}, view=request.view)
    imaginer = RuleImaginer(drawer, request.weights, request.style, request.max_objects, counter=request.counter)
    drawer.size = request.size or imaginer.size
    return imaginer


def _learned(method: str) -> Callable[[ImaginerRequest], Any]:
    def make(request: ImaginerRequest) -> Any:
        from fetch_tidy.imagine.imaginer import GoalImaginer

        return GoalImaginer(method, request.weights, request.style, counter=request.counter, goal_size=request.size)

    return make


IMAGINERS: Registry[ImaginerEntry] = Registry("imaginer", group="fetch_tidy.imaginers", check=_check)
IMAGINERS.register("rule", ImaginerEntry(_rule))
for _name in ("ours", "no_latent", "pix2pix", "cyclegan"):
    IMAGINERS.register(_name, ImaginerEntry(_learned(_name)))  # its weights file says which styles it learned


def make_imaginer(name: str, request: ImaginerRequest) -> Any:
    """The imaginer ``name`` made for ``request``; a style it cannot imagine is a clear error."""
    entry = IMAGINERS.get(name)
    if entry.styles is not None and request.style not in entry.styles:
        raise ConfigError(f"style={request.style!r}: the {name} imaginer knows {', '.join(entry.styles)}")
    return entry.make(request)
