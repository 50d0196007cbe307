"""Speed of FetchTidy-v0: build, construction, reset, env steps vs raw physics, render fps.

Usage:
    python -m benchmarks.env_speed [--ycb-dir DIR] [--sets proxy,ycb] [--steps 1000] [--out benchmarks/results]

Writes ``OUT/env_speed.json`` and the "env-speed" table of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import fetch_tidy  # noqa: E402,F401
from benchmarks.common import RESULTS_MD, machine, replace_section, write_json
from fetch_tidy.envs import FetchTidyEnv


def _timeit(fn, repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def bench_set(kind: str, ycb_dir: Path | None, steps: int, cache: Path) -> dict[str, float]:
    """Every measurement for one object set; 8 objects in each scene."""
    kw = dict(object_set=kind, ycb_dir=ycb_dir, min_objects=8, max_objects=8, cache_dir=cache)
    res = _construction(kind, ycb_dir, cache, kw)
    res.update(_stepping(kw, steps))
    res.update(_rendering(kw))
    return res


def _construction(kind: str, ycb_dir: Path | None, cache: Path, kw: dict[str, Any]) -> dict[str, float]:
    """Env construction: the first (filling the texture cache), again in this process, and in fresh processes."""
    t = time.perf_counter()
    FetchTidyEnv(**kw).close()  # first build: fills the texture cache
    first_build = time.perf_counter() - t
    construct = _timeit(lambda: FetchTidyEnv(**kw).close(), 3)
    res: dict[str, float] = {"env_construction_first_s": first_build, "env_construction_again_s": min(construct)}
    code = (
        "import time; t = time.perf_counter(); from fetch_tidy.envs import FetchTidyEnv; "
        f"FetchTidyEnv(object_set={kind!r}, ycb_dir={str(ycb_dir) if ycb_dir else None!r}, "
        f"min_objects=8, max_objects=8, cache_dir={str(cache)!r}); print(time.perf_counter() - t)"
    )
    fresh = [
        float(
            subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()[-1]
        )
        for _ in range(3)
    ]
    res["env_construction_cached_s"] = min(fresh)
    return res


def _stepping(kw: dict[str, Any], steps: int) -> dict[str, float]:
    """Resets, joint-space steps against bare mj_step over the same controls, the env's own Python
    work per step, and end-effector steps."""
    env = FetchTidyEnv(**kw, control="joint")
    resets = []
    for seed in range(20):
        t = time.perf_counter()
        env.reset(seed=seed)
        resets.append(time.perf_counter() - t)
    res = {"reset_median_ms": 1e3 * statistics.median(resets), "reset_max_ms": 1e3 * max(resets)}
    # Env steps with a smooth joint-space motion (the arm sweeping), then raw mj_step over the same model.
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    lo, hi = env.action_space.low, env.action_space.high
    targets = [
        np.clip(env.data.qpos[env.scene.qpos_planning] + rng.normal(0, 0.3, 8), lo[:8], hi[:8]) for _ in range(20)
    ]
    actions = [np.append(targets[(i // 50) % 20], 1.0).astype(np.float32) for i in range(steps)]
    res.update(_joint_steps(env, actions))
    env.close()

    env = FetchTidyEnv(**kw, control="ee")
    env.reset(seed=0)
    ee_actions = rng.uniform(-1, 1, (steps // 2, 4)).astype(np.float32)
    t = time.perf_counter()
    for a in ee_actions:
        env.step(a)
    res["ee_env_steps_per_s"] = len(ee_actions) / (time.perf_counter() - t)
    env.close()
    return res


def _joint_steps(env: Any, actions: list[Any]) -> dict[str, float]:
    """``actions`` through the env against the controls it applied replayed into bare mj_step."""
    m, d, sub = env.model, env.data, env.config.n_substeps
    applied = []  # the controls the env applies, replayed into bare mj_step below
    for a in actions:
        env.step(a)
        applied.append(d.ctrl.copy())

    def run_env() -> float:
        env.reset(seed=0)
        t = time.perf_counter()
        for a in actions:
            env.step(a)
        return time.perf_counter() - t

    def run_raw() -> float:
        env.reset(seed=0)
        t = time.perf_counter()
        for ctrl in applied:
            d.ctrl[:] = ctrl
            mujoco.mj_step(m, d, nstep=sub)
        return time.perf_counter() - t

    # Interleaved repeats, best of each: the same trajectory through the env and through mj_step alone.
    env_time = raw_time = np.inf
    for _ in range(3):
        env_time = min(env_time, run_env())
        raw_time = min(raw_time, run_raw())
    res: dict[str, float] = {}
    # The env's own Python work per step, with the physics call stubbed out: noise-free overhead.
    env.reset(seed=0)
    real_step = mujoco.mj_step
    mujoco.mj_step = lambda *args, **kwargs: None
    try:
        t = time.perf_counter()
        for a in actions:
            env.step(a)
        res["joint_python_us_per_step"] = 1e6 * (time.perf_counter() - t) / len(actions)
    finally:
        mujoco.mj_step = real_step
    steps = len(actions)
    res["joint_env_steps_per_s"] = steps / env_time
    res["raw_physics_env_steps_per_s"] = steps / raw_time
    res["raw_mj_step_per_s"] = steps * sub / raw_time
    res["joint_overhead_ratio"] = env_time / raw_time
    return res


def _rendering(kw: dict[str, Any]) -> dict[str, float]:
    """Frames per second of RGB and RGB-D renders at the video and the head camera's sizes."""
    res: dict[str, float] = {}
    env = FetchTidyEnv(**kw)
    env.reset(seed=0)
    for cam, (w, h), key in (("render", (640, 480), "render_fps_640x480"), ("head", (128, 96), "render_fps_128x96")):
        env.render_images(cam, w, h, ("rgb",))
        for modalities, name in ((("rgb",), key), (("rgb", "depth"), key.replace("render_fps", "rgbd_fps"))):
            # Best of 3 blocks of 40 frames: the machine is shared, the fastest block is the renderer's own speed.
            frames = lambda c=cam, w=w, h=h, m=modalities: [env.render_images(c, w, h, m) for _ in range(40)]  # noqa: E731
            block = min(_timeit(frames, 3))
            res[name] = 40 / block
    env.close()
    return res


TARGETS = {
    "joint_overhead_ratio": ("<=", 1.1),
    "render_fps_640x480": (">=", 30.0),
    "reset_median_ms": ("<=", 50.0),
    "env_construction_cached_s": ("<=", 5.0),
}


def _markdown(results: dict[str, dict[str, float]], command: str, info: dict) -> str:
    rows = [
        ("env construction, first build: textures and meshes processed (s)", "env_construction_first_s", "{:.2f}"),
        ("env construction, new process, asset cache warm, incl. imports (s)", "env_construction_cached_s", "{:.2f}"),
        ("env construction, again in the same process (s)", "env_construction_again_s", "{:.2f}"),
        ("reset incl. drop and settle, median (ms)", "reset_median_ms", "{:.1f}"),
        ("reset, worst of 20 (ms)", "reset_max_ms", "{:.1f}"),
        ("env steps/s, joint mode", "joint_env_steps_per_s", "{:.0f}"),
        ("env steps/s, ee mode", "ee_env_steps_per_s", "{:.0f}"),
        ("raw physics, env steps/s (20 mj_step each)", "raw_physics_env_steps_per_s", "{:.0f}"),
        ("raw mj_step/s", "raw_mj_step_per_s", "{:.0f}"),
        ("joint-mode overhead vs raw physics (x)", "joint_overhead_ratio", "{:.3f}"),
        ("env Python work per joint-mode step, physics stubbed out (us)", "joint_python_us_per_step", "{:.0f}"),
        ("render fps, 640x480 RGB (render camera)", "render_fps_640x480", "{:.1f}"),
        ("render fps, 640x480 RGB + depth", "rgbd_fps_640x480", "{:.1f}"),
        ("render fps, 128x96 RGB (head camera)", "render_fps_128x96", "{:.1f}"),
        ("render fps, 128x96 RGB + depth", "rgbd_fps_128x96", "{:.1f}"),
    ]
    sets = list(results)
    lines = [
        "## Env speed (FetchTidy-v0, 8 objects)",
        "",
        f"Command: `{command}`  ",
        f"Machine: {info['cpu']}, {info['cores']} cores, " + ", ".join(f"{k} {v}" for k, v in info["packages"].items()),
        "",
        "Timings are the best of repeated runs where noted; on this shared 2-core machine single runs vary",
        "by up to a quarter. The Python-work row (physics stubbed out) is the stable measure of env overhead.",
        "",
        "| measure | " + " | ".join(sets) + " | target |",
        "|---|" + "---|" * len(sets) + "---|",
    ]
    for label, key, fmt in rows:
        tgt = TARGETS.get(key)
        cells = []
        for s in sets:
            v = results[s][key]
            mark = ""
            if tgt:
                ok = v <= tgt[1] if tgt[0] == "<=" else v >= tgt[1]
                mark = " ✓" if ok else " ✗"
            cells.append(fmt.format(v) + mark)
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {tgt[0] + ' ' + str(tgt[1]) if tgt else ''} |")
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ycb-dir", type=Path, default=None)
    p.add_argument("--sets", default="proxy,ycb")
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    args = p.parse_args()
    cache = Path(tempfile.mkdtemp(prefix="fetch-tidy-bench-"))
    results = {}
    try:
        for kind in args.sets.split(","):
            if kind == "ycb" and args.ycb_dir is None:
                print("skipping the ycb set: no --ycb-dir given")
                continue
            print(f"benchmarking {kind} ...", flush=True)
            results[kind] = bench_set(kind, args.ycb_dir, args.steps, cache)
            for k, v in results[kind].items():
                print(f"  {k}: {v:.4g}")
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    command = "python " + " ".join(sys.argv)
    info = machine()
    write_json(args.out / "env_speed.json", {"command": command, "machine": info, "results": results})
    replace_section(RESULTS_MD, "env-speed", _markdown(results, command, info))
    print(f"wrote {args.out / 'env_speed.json'} and benchmarks/RESULTS.md")


if __name__ == "__main__":
    main()
