"""Which tables can the task ordering solve? The ideal move sequence of ``dev`` tables, no physics.

Usage::

    python -m studies.ordering_check --ycb-dir ../shared/ycb [--episodes 200] \\
        [--object-names A,B,...] [--out docs/studies/failures/ordering]

For each ``dev`` table (reset as the benchmark resets it: the same seeds, objects and goals),
:func:`fetch_tidy.motion.ordering.plan_order` plans the whole sequence of moves toward the goals as
the oracle assigns them (alike objects trade goals: ``GroundTruth.nearest_goals``) as if every move
put its object exactly at its target. A table it cannot order (every remaining goal is taken and
no buffer spot is free) fails in any run, whatever the hand does. It writes ``ordering.md``
(every table's objects, drills, moves and buffer moves, or why it is stuck) and, for each stuck
table, a plan of the table at the point it got stuck (objects solid, goals dashed) as PNG.
Only the ``dev`` suite: this is for finding causes.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from tqdm import tqdm

from fetch_tidy import atomic
from fetch_tidy.agents.privileged import GroundTruth
from fetch_tidy.errors import SceneError
from fetch_tidy.geometry import quat_yaw
from fetch_tidy.harness.benchmark import BenchmarkConfig, make_env
from fetch_tidy.motion.ordering import Move, next_move
from fetch_tidy.scene.footprint import Pose2, footprint_corners
from fetch_tidy.scene.table import Table


def order(
    names: Sequence[str], poses: list[Pose2], goals: list[Pose2], table: Table
) -> tuple[list[Move], list[Pose2], str]:
    """The moves ``plan_order`` would make, and the poses and error where it stopped ('' if solved)."""
    current = list(poses)
    moves: list[Move] = []
    for _ in range(3 * len(names) + 1):
        try:
            move = next_move(names, current, goals, table)
        except SceneError as exc:
            return moves, current, str(exc)
        if move is None:
            return moves, current, ""
        moves.append(move)
        current[move.index] = move.target
    return moves, current, "task ordering did not converge"


def plot(path: Path, names: Sequence[str], poses: list[Pose2], goals: list[Pose2], table: Table, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 6.5))
    for i, n in enumerate(names):
        color = f"C{i % 10}"
        for pose, style, tag in ((poses[i], "-", ""), (goals[i], "--", "g")):
            c = [*footprint_corners(n, pose)]
            c.append(c[0])
            ax.plot([p[1] for p in c], [p[0] for p in c], style, color=color)
            ax.text(pose[1], pose[0], f"{i}{tag}", color=color, ha="center", va="center")
    x0, x1 = table.x_range
    w = table.work_half_width
    ax.plot([w, -w, -w, w, w], [x0, x0, x1, x1, x0], ":", color="grey")
    a = np.linspace(-np.pi / 2, np.pi / 2, 100)
    cx, cy = table.reach_center
    for r in table.reach:  # the arm reaches objects between these arcs
        ax.plot(cy + r * np.sin(a), cx + r * np.cos(a), "-.", color="grey", linewidth=0.8)
    ax.set_xlabel("y (m)")
    ax.set_ylabel("x (m), away from the robot")
    ax.set_aspect("equal")
    ax.set_xlim(w + 0.05, -w - 0.05)
    ax.set_ylim(x0 - 0.1, x1 + 0.02)
    ax.set_title(title, fontsize=9)
    with atomic.atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=80, format="png")
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--object-names", default=None, help="comma-separated classes drawn (default: the env's)")
    p.add_argument("--out", type=Path, default=Path("out/ordering"))
    args = p.parse_args()
    names_drawn = tuple(args.object_names.split(",")) if args.object_names else None
    cfg = BenchmarkConfig(
        suite="dev", episodes=args.episodes, object_set="ycb", ycb_dir=args.ycb_dir, object_names=names_drawn
    )
    env = make_env(cfg, render=False).unwrapped
    table = env.config.table
    rows: list[str] = []
    stuck = 0
    for i in tqdm(range(args.episodes), desc="dev tables"):
        env.reset(seed=cfg.episode_seed(i))
        names = env.object_names
        poses = [(float(q[0]), float(q[1]), quat_yaw(q[3:])) for q in env.object_poses()]
        goals = GroundTruth.of(env).nearest_goals()  # the goals as the oracle assigns them
        moves, where, error = order(names, poses, goals, table)
        drills = sum(n == "035_power_drill" for n in names)
        buffers = sum(m.to_buffer for m in moves)
        rows.append(f"| {i} | {len(names)} | {drills} | {len(moves)} | {buffers} | {error or 'solved'} |")
        if error:
            stuck += 1
            labels = [f"{k} {n.split('_', 1)[1]}" for k, n in enumerate(names)]
            lines = [", ".join(labels[a : a + 4]) for a in range(0, len(labels), 4)]
            title = "\n".join([f"dev table {i}: {error}", *lines])
            plot(args.out / f"table{i:04d}.png", names, where, goals, table, title)
    env.close()
    text = "\n".join(
        [
            "# Task ordering of dev tables (ideal moves, no physics)",
            "",
            f"Command: `python -m studies.ordering_check {' '.join(sys.argv[1:])}`",
            "",
            f"Stuck: {stuck} of {args.episodes} tables.",
            "",
            "| episode | objects | drills | moves | buffer moves | result |",
            "|---|---|---|---|---|---|",
            *rows,
        ]
    )
    atomic.write_text(args.out / "ordering.md", text + "\n")
    print(f"stuck: {stuck} of {args.episodes}; wrote {args.out / 'ordering.md'}")


if __name__ == "__main__":
    main()
