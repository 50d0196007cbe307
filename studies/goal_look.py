"""What the imagined-goal agent saw and imagined at the start of chosen episodes of a ``dev`` run, as PNG strips.

Usage::

    python -m studies.goal_look --run out/dev_imagined --episodes 64,185 --out docs/studies/failures/goals

For each episode the agent's first look is taken again (a fresh env at the episode's seed; nothing
moves) and drawn as one strip: the camera image, its segmentation, and the imagined tidy mask
with the targets the agent read from it (circles) and the env's canonical goal (crosses), both
seen through the camera. The caption gives the run's record of the episode (its failure cause)
and the look's repairs (``count_fixes``, ``goal_fixes``). For a goal or targets failure this
shows which stage went wrong: the segmentation, the count, or the imagined layout. Runs on the
``test`` suite are refused: failures are analysed on ``dev`` only.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from fetch_tidy import atomic
from fetch_tidy.agents.skills.robot import SimRobot
from fetch_tidy.harness.benchmark import BenchmarkConfig, make_agent, make_env
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES, SEG_FIRST_OBJECT

#: Pixels of the strip per pixel of the models' 128x96 image.
SCALE = 4
#: A colour per segmentation class: black background, grey table, dim robot, then one distinct hue per object class.
PALETTE = np.zeros((NUM_SEG_CLASSES, 3), np.uint8)
PALETTE[1:SEG_FIRST_OBJECT] = [(150, 150, 150), (90, 70, 110)][: SEG_FIRST_OBJECT - 1]
PALETTE[SEG_FIRST_OBJECT:] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
    (23, 190, 207),
    (255, 255, 120),
][: NUM_SEG_CLASSES - SEG_FIRST_OBJECT]


def look(cfg: BenchmarkConfig, index: int, record: dict[str, Any]) -> Image.Image:
    """The strip of episode ``index`` of a run of ``cfg`` (``record``: its stored record)."""
    env = make_env(cfg, render=False)
    agent = make_agent(cfg, cfg.episode_seed(index))
    try:
        env.reset(seed=cfg.episode_seed(index))
        core = env.unwrapped
        eyes, seen = agent.aim(SimRobot(env, None))
        last = agent.last
        assert last is not None
        names, goals = list(core.object_names), np.asarray(core.goal_poses)  # the canonical goal
    finally:
        agent.close()
        env.close()
    w, h = eyes.size
    size = (w * SCALE, h * SCALE)

    def panel(img: np.ndarray) -> Image.Image:
        return Image.fromarray(img).resize(size, Image.NEAREST)

    tidy = panel(PALETTE[last.tidy_mask])
    draw = ImageDraw.Draw(tidy)
    for u, v in SCALE * eyes.seen_at(names, goals[:, :2]):
        draw.line([(u - 6, v - 6), (u + 6, v + 6)], fill=(255, 255, 255), width=2)
        draw.line([(u - 6, v + 6), (u + 6, v - 6)], fill=(255, 255, 255), width=2)
    for u, v in SCALE * eyes.seen_at(last.names, last.goals[:, :2]):
        draw.ellipse([(u - 5, v - 5), (u + 5, v + 5)], outline=(255, 40, 40), width=2)
    strip = Image.new("RGB", (3 * size[0], size[1] + 44), (255, 255, 255))
    for k, img in enumerate((panel(last.rgb), panel(PALETTE[last.semantic_mask]), tidy)):
        strip.paste(img, (k * size[0], 44))
    text = ImageDraw.Draw(strip)
    outcome = record.get("failure_cause") or "tidy"
    text.text((6, 4), f"episode {index} (seed {cfg.episode_seed(index)}); the run recorded: {outcome}", fill=0)
    fixes = "; ".join(seen.count_fixes + seen.goal_fixes) or "none"
    text.text((6, 24), f"camera | its segmentation | imagined goal: targets o, canonical x | repairs: {fixes}", fill=0)
    return strip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", type=Path, required=True, help="a benchmark output folder of the imagined agent")
    p.add_argument("--episodes", required=True, help="comma-separated episode indices")
    p.add_argument("--out", type=Path, required=True, help="folder for epNNNN.png")
    args = p.parse_args()
    settings = json.loads((args.run / "settings.json").read_text())
    if settings.get("suite") != "dev":
        raise SystemExit(f"{args.run} is not a dev-suite run (suite={settings.get('suite')!r}); analyse dev runs only")
    if settings.get("agent") != "imagined":
        raise SystemExit(f"{args.run} ran the {settings.get('agent')} agent; only the imagined agent imagines a goal")
    cfg = BenchmarkConfig.from_key(settings)
    args.out.mkdir(parents=True, exist_ok=True)
    for index in (int(i) for i in args.episodes.split(",")):
        path = args.run / "episodes" / f"ep{index:04d}.json"
        record = json.loads(path.read_text()) if path.exists() else {}
        png = args.out / f"ep{index:04d}.png"
        atomic.write_image(png, np.asarray(look(cfg, index, record)))
        print(f"wrote {png}")


if __name__ == "__main__":
    main()
