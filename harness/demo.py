"""The demo: the imagined-goal agent tidies one fresh table, filmed.

The MP4 opens on what the robot saw and what it imagined (camera image | imagined tidy table |
imagined tidy mask), then shows the execution from the render camera with the imagined goal
beside it, and ends on the result.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from fetch_tidy.agents.base import episode_steps
from fetch_tidy.agents.imagined import Imagination, ImaginedConfig, ImaginedGoalAgent
from fetch_tidy.agents.privileged import GroundTruth
from fetch_tidy.data.sheet import colorize
from fetch_tidy.harness.progress import watch
from fetch_tidy.judges.final import judge_final
from fetch_tidy.video import write_mp4

#: Size of the execution view; the goal panel beside it is half as wide.
VIEW = (512, 384)
FPS = 16


@dataclass
class DemoResult:
    """What the demo did: the objects, the verdicts, the times and the video."""

    objects: list[str]
    success: bool
    tidy: bool
    placed: int
    wall_s: float
    sim_s: float
    goal_count_consistent: bool
    goal_fixes: list[str]
    video: Path | None
    object_set: str = ""


def _fit(img: npt.NDArray[np.uint8], size: tuple[int, int]) -> npt.NDArray[np.uint8]:
    return np.asarray(cv2.resize(img, size, interpolation=cv2.INTER_NEAREST), dtype=np.uint8)


def _label(img: npt.NDArray[np.uint8], text: str) -> npt.NDArray[np.uint8]:
    out = img.copy()
    cv2.rectangle(out, (0, 0), (out.shape[1], 22), (0, 0, 0), -1)
    cv2.putText(out, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def goal_panel(im: Imagination) -> npt.NDArray[np.uint8]:
    """The imagined goal: tidy RGB over tidy mask, (VIEW height, VIEW width / 2, 3)."""
    w, h = VIEW[0] // 2, VIEW[1] // 2
    top = _label(_fit(im.tidy_rgb, (w, h)), "imagined goal")
    bottom = _label(_fit(colorize(im.tidy_mask), (w, h)), "imagined mask")
    return np.vstack([top, bottom])


def intro_frame(im: Imagination) -> npt.NDArray[np.uint8]:
    """What the robot saw beside what it imagined."""
    seen = _label(_fit(im.rgb, VIEW), "what the robot sees (top camera)")
    return np.hstack([seen, goal_panel(im)])


def run_demo(
    seed: int = 0,
    n_objects: int | None = None,
    config: ImaginedConfig | None = None,
    env_kwargs: dict[str, Any] | None = None,
    out: str | Path | None = "out/demo.mp4",
    progress: bool = False,
) -> DemoResult:
    """Tidy one table with the imagined-goal agent; film it to ``out`` (None: no video).

    ``progress`` shows a bar of the episode on stderr (objects at their goal, what the hand does)."""
    import gymnasium as gym

    import fetch_tidy  # noqa: F401  (registers the env)

    kwargs = {"control": "joint", **(env_kwargs or {})}
    kwargs["max_episode_steps"] = episode_steps(8, kwargs)
    if out is not None:
        kwargs.update(render_mode="rgb_array", render_size=VIEW)
    env: Any = gym.make("FetchTidy-v0", **kwargs)
    agent = ImaginedGoalAgent(config, seed=seed)
    frames: list[npt.NDArray[np.uint8]] = []
    try:
        options = {"n_objects": n_objects} if n_objects else None
        obs, _ = env.reset(seed=seed, options=options)
        truth = GroundTruth.of(env)  # to judge and describe by, never handed to the agent
        count = [0]

        def on_step(obs: dict[str, Any], info: dict[str, Any]) -> None:
            count[0] += 1
            if out is not None and count[0] % 3 == 0 and agent.last is not None:
                frames.append(np.hstack([env.render(), goal_panel(agent.last)]))

        report, wall = watch(agent, env, obs, on_step, progress)
        names, _, verdict, tidy = judge_final(truth)
        seen = report.perception
        im = agent.last
        video = None
        if out is not None and im is not None:
            text = (
                f"{'TIDY' if verdict.success else 'NOT TIDY'}: {sum(o.placed for o in verdict.objects)} of "
                f"{len(names)} placed, {report.sim_time:.0f} s simulated"
            )
            video = _write_video(Path(out), frames, im, _label(np.hstack([env.render(), goal_panel(im)]), text))
        return DemoResult(
            objects=names,
            success=verdict.success,
            tidy=tidy.tidy,
            placed=sum(o.placed for o in verdict.objects),
            wall_s=wall,
            sim_s=report.sim_time,
            goal_count_consistent=seen is not None and seen.goal_count_consistent,
            goal_fixes=[] if seen is None else list(seen.goal_fixes),
            video=video,
            object_set=truth.scene.library.describe(),
        )
    finally:
        agent.close()
        env.close()


def _write_video(
    path: Path, frames: list[npt.NDArray[np.uint8]], im: Imagination, ending: npt.NDArray[np.uint8]
) -> Path:
    """The demo's MP4: two seconds of what the robot saw and imagined, the episode, two seconds of its end."""
    write_mp4([intro_frame(im)] * (2 * FPS) + frames + [ending] * (2 * FPS), path, fps=FPS)
    return path
