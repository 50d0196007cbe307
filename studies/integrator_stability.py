"""Which MuJoCo integrator keeps FetchTidy-v0 stable under random actions.

Usage: ``python -m studies.integrator_stability --ycb-dir ../shared/ycb [--seeds 100] [--steps 400]
[--integrators implicit,implicitfast,euler]``.

For each integrator and both control modes (joint, ee), ``--seeds`` rollouts of ``--steps``
random actions (8 YCB objects, the action space seeded with the reset seed) count as unstable
when MuJoCo reports bad accelerations, velocities or positions (the env then truncates the
episode with ``info["unstable"]``) or an observation is not finite. The env's own integrator is
``implicit``; the others are set on its model after construction, everything else unchanged.
Written into RESULTS.md ("integrator-stability"); no timing, outcomes only.
"""

from __future__ import annotations

import argparse
import sys

import mujoco
import numpy as np
from tqdm import tqdm

from benchmarks.common import STUDIES_MD, replace_section
from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.stats import wilson
from fetch_tidy.versions import describe, versions

INTEGRATORS = {
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}


def rollouts(ycb_dir: str | None, integrator: str, control: str, seeds: int, steps: int) -> list[str]:
    """One line per unstable rollout: seed, step and reason."""
    env = FetchTidyEnv(object_set="ycb", ycb_dir=ycb_dir, control=control, max_objects=8)
    env.unwrapped.model.opt.integrator = INTEGRATORS[integrator]
    bad = []
    for seed in tqdm(range(seeds), desc=f"{integrator}, {control}", unit="rollout", leave=False):
        env.reset(seed=seed)
        env.action_space.seed(seed)
        for k in range(steps):
            obs, _, _, truncated, info = env.step(env.action_space.sample())
            if truncated or not all(np.isfinite(v).all() for v in obs.values()):
                bad.append(f"seed {seed}, step {k}: {info.get('unstable', 'non-finite observation')}")
                break
    env.close()
    return bad


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ycb-dir", default=None)
    p.add_argument("--seeds", type=int, default=100, help="rollouts per integrator and control mode")
    p.add_argument("--steps", type=int, default=400, help="random actions per rollout")
    p.add_argument("--integrators", default="implicit,implicitfast,euler")
    args = p.parse_args()
    names = args.integrators.split(",")
    unknown = [n for n in names if n not in INTEGRATORS]
    if unknown:
        p.error(f"unknown integrator(s) {unknown}; allowed: {', '.join(INTEGRATORS)}")
    lines = [
        "## Integrator stability under random actions (`studies/integrator_stability.py`)",
        "",
        f"Command: `python -m studies.integrator_stability {' '.join(sys.argv[1:])}`  ",
        f"{describe(versions())}. Per integrator: {args.seeds} rollouts in each control mode, {args.steps} "
        "random actions each (8 YCB objects); unstable: MuJoCo's bad qacc / qvel / qpos, or a non-finite "
        "observation.",
        "",
        "| integrator | unstable rollouts | rate (95 % CI) | first ones |",
        "|---|---|---|---|",
    ]
    for name in names:
        bad = [b for control in ("joint", "ee") for b in rollouts(args.ycb_dir, name, control, args.seeds, args.steps)]
        n = 2 * args.seeds
        lo, hi = wilson(len(bad), n)
        first = "; ".join(bad[:2]) or "-"
        lines.append(
            f"| {name} | {len(bad)}/{n} | {100 * len(bad) / n:.1f} % ({100 * lo:.1f}-{100 * hi:.1f} %) | {first} |"
        )
        print(lines[-1], flush=True)
    body = "\n".join(lines)
    replace_section(STUDIES_MD, "integrator-stability", body)
    print(body)


if __name__ == "__main__":
    main()
