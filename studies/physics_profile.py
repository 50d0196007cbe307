"""Where the physics time goes: MuJoCo's stage timers for the tidy scene, against a reference scene.

Usage: ``python -m studies.physics_profile --ycb-dir ../shared/ycb [--steps 400] [--warmup 50] [--rounds 15]
[--seed 3]``.

1. One oracle episode (YCB, 8 objects, dev suite) is run, and the simulator's full state is
   kept at the first control step of each typical situation: **settled** (after the reset,
   arm tucked), **arm moving** (joints moving, nothing held or touched), **grasping** (fingers
   touching an object standing on the table) and **carrying** (an object held off the table).
2. From each kept state the bare model is stepped ``--warmup`` untimed steps (setting a state
   wakes every sleeping object; those at rest sleep again within them, as they did in the
   episode), then ``--steps`` times with ``mj_step`` (the controls as they were).
   gymnasium-robotics' ``fetch/pick_and_place.xml`` (the same Fetch, one box) is stepped the
   same way from its settled start, in the same process, as the reference. The wall time per
   step is the fastest of ``--rounds`` rounds, each timing every scene once in turn (others' work
   only ever slows a round down); a last pass per scene, with MuJoCo's timers,
   gives each stage's share, the awake trees, contacts and constraint rows.
3. The episode's wall time is split by a profiler into physics (``mj_step``), planning, the
   grasp and place poses (IK and their checks), rendering, perception, imagination and the rest.

The tables go into RESULTS.md ("physics-profile"). Timings depend on the machine and its load:
run it on an idle machine; the ratio to the reference, measured in one run, is what to compare.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from benchmarks.common import STUDIES_MD, machine, replace_section
from fetch_tidy import constants as C
from fetch_tidy.harness.benchmark import BenchmarkConfig, make_env, run_one
from fetch_tidy.versions import describe, versions

FULL = mujoco.mjtState.mjSTATE_INTEGRATION
SITUATIONS = ("settled", "arm moving", "grasping", "carrying")
#: MuJoCo's timers of one step, in the order they run (mjtTimer names without the prefix).
STAGES = (
    "POS_KINEMATICS",
    "POS_INERTIA",
    "POS_COLLISION",
    "POS_MAKE",
    "POS_PROJECT",
    "VELOCITY",
    "ACTUATION",
    "CONSTRAINT",
    "ADVANCE",
)
#: The parts of an episode's wall time, each the summed cumulative time of functions that never
#: call one another: (file, function) pairs from the profile.
PARTS = (
    ("physics (mj_step)", (("~", "<built-in method mujoco._functions.mj_step>"),)),
    ("planning (RRT-Connect and its collision checks)", (("planner.py", "plan"),)),
    ("grasp and place poses (IK, checks)", (("move_poses.py", "candidate"), ("move_poses.py", "replan_place"))),
    ("rendering the cameras", (("rendering.py", "render"),)),
    ("reading the scene (segmentation, poses)", (("reader.py", "read"),)),
    ("imagining the goal and reading its targets", (("imagined.py", "_aim"),)),
)


class Keeper:
    """A step hook that keeps the full state at the first step of each situation."""

    def __init__(self, env: Any) -> None:
        core = env.unwrapped
        self.m, self.d, self.scene = core.model, core.data, core.scene
        self.table_z = core.config.table.height
        self.states: dict[str, np.ndarray] = {"settled": self._state()}
        m = self.m
        self.fingers = {m.body(n).id for n in (C.GRIPPER_BODY, *C.FINGER_BODIES)}
        self.objects = set(int(b) for b in self.scene.slot_bodies)

    def _state(self) -> np.ndarray:
        out = np.empty(mujoco.mj_stateSize(self.m, FULL))
        mujoco.mj_getState(self.m, self.d, out, FULL)
        return out

    def situation(self) -> str | None:
        m, d = self.m, self.d
        z = np.array([d.xpos[b][2] for b in self.scene.slot_bodies])
        if (z > self.table_z + 0.04).any() and (z < self.table_z + 1.0).any():
            return "carrying"
        for c in d.contact[: d.ncon]:
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            if (b1 in self.fingers and b2 in self.objects) or (b2 in self.fingers and b1 in self.objects):
                return "grasping"
        if np.abs(d.qvel[self.scene.dof_planning]).max() > 0.05:
            return "arm moving"
        return None

    def __call__(self, obs: dict[str, Any], info: dict[str, Any]) -> None:
        s = self.situation()
        if s is not None and s not in self.states:
            self.states[s] = self._state()


def _start(m: mujoco.MjModel, d: mujoco.MjData, start: np.ndarray, warmup: int) -> None:
    """Set the full state ``start`` and step ``warmup`` untimed steps from it."""
    mujoco.mj_setState(m, d, start, FULL)
    mujoco.mj_forward(m, d)
    for _ in range(warmup):
        mujoco.mj_step(m, d)


def _timed_pass(m: mujoco.MjModel, d: mujoco.MjData, start: np.ndarray, steps: int, warmup: int) -> float:
    """Microseconds per ``mj_step`` over ``steps`` steps from ``start``, after ``warmup`` untimed ones."""
    _start(m, d, start, warmup)
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return (time.perf_counter() - t0) / steps * 1e6


def step_profile(m: mujoco.MjModel, d: mujoco.MjData, start: np.ndarray, steps: int, warmup: int) -> dict[str, float]:
    """From ``start``: mean contacts, constraint rows and awake kinematic trees per step, and each
    stage's share of the step (timed by MuJoCo's timers). The pass starts with ``warmup`` untimed
    steps: setting a state wakes every sleeping object, and those at rest fall asleep again within them."""
    _start(m, d, start, warmup)
    for t in d.timer:
        t.duration, t.number = 0.0, 0
    ncon, nefc, awake = [], [], []
    # MuJoCo fills its timers only with a clock callback, whose calls from Python slow the step:
    # the wall time per step comes from separate passes (:func:`wall_times`).
    mujoco.set_mjcb_time(lambda: time.perf_counter() * 1e3)
    try:
        for _ in range(steps):
            mujoco.mj_step(m, d)
            ncon.append(d.ncon)
            nefc.append(d.nefc)
            awake.append(d.ntree_awake)
    finally:
        mujoco.set_mjcb_time(None)
    out = {
        "contacts": float(np.mean(ncon)),
        "constraint_rows": float(np.mean(nefc)),
        "awake_trees": float(np.mean(awake)),
    }
    timed = {stage: d.timer[getattr(mujoco.mjtTimer, f"mjTIMER_{stage}")].duration for stage in STAGES}
    whole = d.timer[mujoco.mjtTimer.mjTIMER_STEP].duration
    for stage, t in timed.items():
        out[stage] = 100 * t / whole if whole else float("nan")
    return out


def wall_times(
    runs: list[tuple[mujoco.MjModel, mujoco.MjData, np.ndarray]], steps: int, warmup: int, rounds: int
) -> list[float]:
    """Microseconds per ``mj_step`` of each (model, data, start state): the fastest of ``rounds``
    rounds that time every run once, in turn. On a shared machine a round is only ever slowed by
    others' work, so the fastest is the step's own cost, and the rounds interleave the scenes so
    that no scene gets the machine's quiet moments alone."""
    times: list[list[float]] = [[] for _ in runs]
    for _ in range(rounds):
        for k, (m, d, start) in enumerate(runs):
            times[k].append(_timed_pass(m, d, start, steps, warmup))
    return [float(np.min(t)) for t in times]


def reference() -> tuple[mujoco.MjModel, mujoco.MjData, np.ndarray]:
    """gymnasium-robotics' Fetch pick-and-place scene and its settled state."""
    import gymnasium_robotics

    xml = Path(gymnasium_robotics.__file__).parent / "envs" / "assets" / "fetch" / "pick_and_place.xml"
    m = mujoco.MjModel.from_xml_path(str(xml))
    d = mujoco.MjData(m)
    for _ in range(200):
        mujoco.mj_step(m, d)
    start = np.empty(mujoco.mj_stateSize(m, FULL))
    mujoco.mj_getState(m, d, start, FULL)
    return m, d, start


def episode_parts(stats: pstats.Stats, total: float) -> list[tuple[str, float]]:
    """Seconds of the episode in each of :data:`PARTS`, from the profile's cumulative times."""
    raw = stats.stats  # type: ignore[attr-defined]
    out = []
    for part, keys in PARTS:
        out.append((part, sum(v[3] for (f, _, fn), v in raw.items() if any(k in f and fn == n for k, n in keys))))
    out.append(("everything else (control, straight-line moves, judging)", max(0.0, total - sum(t for _, t in out))))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--warmup", type=int, default=50, help="untimed steps from each kept state first")
    p.add_argument("--rounds", type=int, default=15, help="timed passes of each state, in turn (the fastest counts)")
    p.add_argument("--seed", type=int, default=3, help="dev-suite episode to profile")
    p.add_argument("--agent", choices=("oracle", "imagined"), default="oracle", help="whose episode to profile")
    args = p.parse_args()
    cfg = BenchmarkConfig(
        agent=args.agent, suite="dev", episodes=1000, objects=(8, 8), object_set="ycb", ycb_dir=args.ycb_dir
    )
    keepers: list[Keeper] = []

    def watcher(env: Any) -> Keeper:
        keepers.append(Keeper(env))
        return keepers[-1]

    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    record = run_one(cfg, args.seed, None, watcher=watcher).to_json()
    prof.disable()
    total = time.perf_counter() - t0
    print("episode", record["success"], f"{total:.1f} s wall, {record['sim_time_s']:.1f} s simulated")
    # The env closed with the episode; a fresh one of the same scene steps the kept states.
    env = make_env(cfg, render=False)
    env.reset(seed=cfg.episode_seed(args.seed))
    m, d = env.unwrapped.model, env.unwrapped.data
    keeper = keepers[0]
    labels = [f"tidy scene, {name}" for name in SITUATIONS if name in keeper.states]
    runs = [(m, d, keeper.states[name]) for name in SITUATIONS if name in keeper.states]
    labels.append("reference: gymnasium-robotics pick_and_place.xml")
    runs.append(reference())
    walls = wall_times(runs, args.steps, args.warmup, args.rounds)
    rows = []
    for label, (rm, rd, start), wall in zip(labels, runs, walls, strict=True):
        rows.append((label, {"wall_us": wall, **step_profile(rm, rd, start, args.steps, args.warmup)}))
    env.close()
    lines = _step_table(args, rows)
    parts = episode_parts(pstats.Stats(prof), total)
    lines += [
        "",
        f"Where one {args.agent} episode's wall time goes (dev episode {args.seed}, 8 objects, "
        f"{total:.1f} s wall for {record['sim_time_s']:.1f} s simulated; profiled, which slows it):",
        "",
        "| part | seconds | share |",
        "|---|---|---|",
    ]
    lines += [f"| {k} | {v:.1f} | {100 * v / total:.0f} % |" for k, v in parts]
    body = "\n".join(lines)
    replace_section(STUDIES_MD, "physics-profile", body)
    print(body)


def _step_table(args: argparse.Namespace, rows: list[tuple[str, dict[str, Any]]]) -> list[str]:
    """The per-scene ``mj_step`` table (the last row the reference scene)."""
    ref = rows[-1][1]
    info = machine()
    lines = [
        "## Physics profile (`studies/physics_profile.py`)",
        "",
        f"Command: `python -m studies.physics_profile {' '.join(sys.argv[1:])}`  ",
        f"Machine: {info['cpu']}, {info['cores']} cores. {describe(versions())}. "
        f"Per `mj_step`: the fastest of {args.rounds} rounds, each timing {args.steps} steps of every "
        f"scene in turn after {args.warmup} untimed ones from its kept state; awake trees: the robot's "
        "and those of the objects not asleep (mean over the steps); "
        "each stage's share of the step in %.",
        "",
        "| scene | step (us) | speed / reference's | awake trees | contacts | constraint rows | "
        + " | ".join(s.lower().replace("_", " ") + " %" for s in STAGES)
        + " |",
        "|---|" + "---|" * (5 + len(STAGES)),
    ]
    for label, r in rows:
        lines.append(
            f"| {label} | {r['wall_us']:.0f} | {ref['wall_us'] / r['wall_us']:.2f} | {r['awake_trees']:.1f} "
            f"| {r['contacts']:.1f} "
            f"| {r['constraint_rows']:.0f} | " + " | ".join(f"{r[s]:.0f}" for s in STAGES) + " |"
        )
    return lines


if __name__ == "__main__":
    main()
