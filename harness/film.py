"""Filming a benchmark episode: the frames of its MP4, taken from the env's render camera as it steps."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from fetch_tidy.agents.skills.robot import StepHook


def chain(first: StepHook | None, then: StepHook) -> StepHook:
    """A step hook calling ``first`` (if any), then ``then``."""

    def hook(obs: dict[str, Any], info: dict[str, Any]) -> None:
        if first is not None:
            first(obs, info)
        then(obs, info)

    return hook


class Film:
    """Frames of an episode for its MP4 (nothing when ``path`` is None): the first and last scene
    and every third 25 Hz control step (~8 frames per simulated second, played twice real time)."""

    def __init__(self, env: Any, path: str | None) -> None:
        self.env, self.path = env, path
        self.frames: list[np.ndarray] = []
        self.count = 0
        self.on_step: Callable[[dict[str, Any], dict[str, Any]], None] | None = None if path is None else self._step

    def _step(self, obs: dict[str, Any], info: dict[str, Any]) -> None:
        self.count += 1
        if self.count % 3 == 0:
            self.frames.append(self.env.render())

    def shoot(self) -> None:
        if self.path is not None:
            self.frames.append(self.env.render())

    def finish(self) -> None:
        from fetch_tidy.video import write_mp4

        if self.path is not None:
            self.shoot()
            write_mp4(self.frames, self.path, fps=16)
