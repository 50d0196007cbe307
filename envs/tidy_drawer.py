"""Draws tidy scenes with FetchTidy-v0's own renderer: the rule-based imaginer's ``draw``, and the
rule imaginer's registration (its drawing is the robot's own simulation of a tidy table: its object
models, no episode state)."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from fetch_tidy.imagine.imaginers import ImaginerEntry, ImaginerRequest
from fetch_tidy.imagine.rule_based import RuleImaginer
from fetch_tidy.scene.tidy import TidyStyle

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


class EnvDrawer:
    """``draw(names, style)``: the named objects at their tidy spots (the env's tidy rule in
    ``style``), rendered from ``view``; returns (semantic mask, RGB).

    Args:
        env_kwargs: FetchTidy-v0 settings (object set, YCB folder, ...); ``tidy_style`` is set per call.
        view / size: camera and (width, height) of the drawing.
    """

    def __init__(self, env_kwargs: dict[str, Any], view: str = "top", size: tuple[int, int] = (128, 96)) -> None:
        self.env_kwargs = {k: v for k, v in env_kwargs.items() if k != "tidy_style"}
        self.view, self.size = view, size
        self._envs: dict[str, Any] = {}

    def _env(self, style: str) -> Any:
        if style not in self._envs:
            from fetch_tidy.envs import FetchTidyEnv

            self._envs[style] = FetchTidyEnv(**self.env_kwargs, tidy_style=TidyStyle(arrangement=style))
        return self._envs[style]

    def __call__(self, names: list[str], style: str) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]]:
        env = self._env(style)
        env.reset(seed=0, options={"objects": list(names)})
        env.arrange(env.goal_poses)
        img = env.render_images(self.view, *self.size, ("rgb", "segmentation"))
        return img["segmentation"][0].astype(np.uint8), np.asarray(img["rgb"], dtype=np.uint8)

    def close(self) -> None:
        """Close the envs."""
        for env in self._envs.values():
            env.close()
        self._envs.clear()


def _rule(request: ImaginerRequest) -> RuleImaginer:
    settings = {k: v for k, v in request.env.items() if k in DRAW_SETTINGS and v is not None}
    for key in ("ycb_dir", "cache_dir"):
        if key in settings:
            settings[key] = str(settings[key])
    drawer = EnvDrawer({**settings, "control": "joint", "arm_start": "tucked"}, view=request.view)
    imaginer = RuleImaginer(drawer, request.weights, request.style, request.max_objects, counter=request.counter)
    drawer.size = request.size or imaginer.size
    return imaginer


#: The rule imaginer's registration (:data:`~fetch_tidy.imagine.imaginers.IMAGINERS`): every style the env knows.
RULE = ImaginerEntry(_rule)
