"""Can the Fetch gripper hold the master chef can? Forced top-down grasps, measured in the simulator.

Usage: ``python -m studies.chef_can --ycb-dir ../shared/ycb [--episodes 10]``.

The can (002_master_chef_can) is out of the default object set because its diameter equals the
gripper's full opening. This measures both facts in the simulator (the widest gap between the
finger pads with the gripper fully open; the can's collision diameter) and then lets the oracle
try anyway: the grasp generator is made to offer centred top-down grasps of the can (the
fingers fully open, at eight hand yaws and every grasp depth) on ``--episodes`` tables holding
the can alone, and the episodes are judged as usual. The numbers go into RESULTS.md.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

import numpy as np

from benchmarks.common import STUDIES_MD, machine, replace_section
from fetch_tidy import constants as C
from fetch_tidy.agents.skills import move_poses
from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.harness.benchmark import BenchmarkConfig, run_one
from fetch_tidy.motion.grasps import Grasp, grip_heights, wrap_angle
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.stats import Rate

CAN = "002_master_chef_can"


def widest_gap(ycb_dir: str | None) -> tuple[float, float]:
    """Gap between the finger pads with the gripper fully open, and the can's collision diameter, metres."""
    env = FetchTidyEnv(object_set="ycb", ycb_dir=ycb_dir, objects=(CAN,))
    env.reset(seed=0, options={"objects": [CAN]})
    m, d = env.model, env.data
    hold = d.qpos[env.scene.qpos_planning].copy()
    for _ in range(50):
        env.step(np.append(hold, 1.0).astype(np.float32))
    pads = []
    for name in C.FINGER_BODIES:
        g = next(i for i in range(m.ngeom) if m.geom_bodyid[i] == m.body(name).id and m.geom_contype[i])
        pads.append((d.geom_xpos[g].copy(), float(m.geom_size[g][1])))
    gap = float(np.linalg.norm(pads[0][0] - pads[1][0])) - pads[0][1] - pads[1][1]
    body = env.scene.slot_bodies[0]
    can = next(i for i in range(m.ngeom) if m.geom_bodyid[i] == body and m.geom_contype[i] and m.geom_type[i] == 5)
    diameter = 2 * float(m.geom_size[can][0])
    env.close()
    return gap, diameter


def forced_grasps(name: str, yaw: float, n_symmetric: int = 4) -> list[Grasp]:
    """Centred top-down grasps with the fingers fully open (what the real generator refuses for the can)."""
    width = 2 * object_info(name).half_extents[0]  # the can's width: Grasp.opening then opens the fingers fully
    hands = [math.pi / 2 + k * math.pi / n_symmetric for k in range(2 * n_symmetric)]
    return [Grasp(wrap_angle(h), wrap_angle(h - yaw), z, width) for z in grip_heights(name) for h in hands]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--episodes", type=int, default=10)
    args = p.parse_args()
    gap, diameter = widest_gap(args.ycb_dir)
    move_poses.top_down_grasps = forced_grasps  # type: ignore[assignment]
    cfg = BenchmarkConfig(
        agent="oracle",
        suite="dev",
        episodes=args.episodes,
        objects=(1, 1),
        object_set="ycb",
        ycb_dir=args.ycb_dir,
        object_names=(CAN,),
    )
    records: list[dict[str, Any]] = [run_one(cfg, i, None).to_json() for i in range(args.episodes)]
    placed = Rate(sum(all(r["placed"]) for r in records), len(records))
    ended = {
        "upright on the table": sum(r["upright"][0] and r["on_table"][0] for r in records),
        "fallen or off the table": sum(not (r["upright"][0] and r["on_table"][0]) for r in records),
    }
    tries = [t for r in records for m in r["move_log"] for t in m["tries"]]
    refused: dict[str, int] = {}
    for r in records:
        for m in r["move_log"]:
            for k, v in m["refused"].items():
                refused[k] = refused.get(k, 0) + v
    outcomes: dict[str, int] = {}
    for t in tries:
        outcomes[t["reason"] or "placed"] = outcomes.get(t["reason"] or "placed", 0) + 1
    info = machine()
    body = "\n".join(
        [
            "## The master chef can (002_master_chef_can)",
            "",
            f"Command: `python -m studies.chef_can {' '.join(sys.argv[1:])}`  ",
            f"Machine: {info['cpu']}; mujoco {info['packages'].get('mujoco')}.",
            "",
            f"- Widest gap between the finger pads, gripper fully open: {gap * 100:.2f} cm; the can's diameter: "
            f"{diameter * 100:.2f} cm.",
            f"- Forced centred top-down grasps (fingers fully open, 8 hand yaws x {len(grip_heights(CAN))} depths) on "
            f"{len(records)} dev tables holding the can alone: at its goal {placed.format()}; the can ended "
            f"{', '.join(f'{k} {v}' for k, v in ended.items())}; grasp attempts made "
            f"{len(tries)} ({', '.join(f'{k} {v}' for k, v in sorted(outcomes.items())) or 'none'}); grasps "
            f"refused before any motion: {', '.join(f'{k} {v}' for k, v in sorted(refused.items())) or 'none'}.",
        ]
    )
    replace_section(STUDIES_MD, "chef_can", body)
    print(body)


if __name__ == "__main__":
    main()
