"""A progress bar for one tidy episode: objects at their goal, simulated time, and what the hand is doing."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from tqdm import tqdm

from fetch_tidy.agents.privileged import GroundTruth

#: Metres above the table at which an object counts as lifted by the hand.
LIFTED = 0.03

StepHook = Callable[[dict[str, Any], dict[str, Any]], None]


class EpisodeProgress:
    """An ``on_step`` hook that shows a tqdm bar of the episode; chain another hook through ``then``.

    The bar counts objects within the goal threshold (``info["placed"]``); its note gives the
    simulated time and, as a display for people (the agent never sees it), the object the hand
    has lifted off the table, if any.

    Args:
        env: the env being run (just reset).
        then: a hook to call after the bar's (videos).
        enabled: False gives a hook that only calls ``then``.
        every: env steps between bar refreshes.
    """

    def __init__(self, env: Any, then: StepHook | None = None, enabled: bool = True, every: int = 10) -> None:
        self._truth = GroundTruth.of(env)  # for people watching; the agent never sees it
        self._then = then
        self._every = every
        self._steps = 0
        n = len(self._truth.names)
        self.bar = tqdm(
            total=n, unit="obj", desc="objects at their goal", disable=not enabled, leave=True, mininterval=1.0
        )

    def __call__(self, obs: dict[str, Any], info: dict[str, Any]) -> None:
        self._steps += 1
        if self._steps % self._every == 0 and not self.bar.disable:
            truth = self._truth
            n = len(truth.names)
            placed = _at_a_goal(truth)
            # Object origins are at their bottom centre: a resting object is at the table's height.
            heights = truth.poses()[:, 2] - truth.config.table.height
            lifted = int(np.argmax(heights)) if n and heights.max() > LIFTED else None
            doing = f"carrying {truth.names[lifted]}" if lifted is not None else "planning, reaching or placing"
            self.bar.set_postfix_str(f"{self._steps * truth.config.control_dt:.0f} s simulated, {doing}", refresh=False)
            self.bar.update(placed - self.bar.n)  # redraws at most once a second
        if self._then is not None:
            self._then(obs, info)

    def close(self) -> None:
        """End the bar."""
        self.bar.close()


def watch(agent: Any, env: Any, obs: dict[str, Any], then: StepHook | None, enabled: bool) -> tuple[Any, float]:
    """Run ``agent`` on the episode ``env`` was just reset to, under a progress bar (``enabled``)
    that chains ``then``; its report and the episode's wall seconds."""
    t0 = time.perf_counter()
    bar = EpisodeProgress(env, then, enabled=enabled)
    try:
        report = agent.run_episode(env, obs, bar)
    finally:
        bar.close()
    return report, time.perf_counter() - t0


def _at_a_goal(truth: GroundTruth) -> int:
    """Objects within the env's goal threshold of a goal of their class (objects of one class are alike)."""
    positions = truth.poses()[:, :2]
    goals = np.asarray(truth.goals)[:, :2]
    names = np.array(truth.names)
    count = 0
    for name in set(truth.names):
        mine = names == name
        d = np.linalg.norm(positions[mine, None] - goals[None, mine], axis=-1)
        count += min(int((d.min(axis=1) < truth.config.distance_threshold).sum()), int(mine.sum()))
    return count
