"""``fetch-tidy render | tidy | benchmark | demo | info``: run episodes, film them, judge them."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from fetch_tidy.cli.args import (
    MP4,
    YCB_DIR_HELP,
    agent_args,
    agent_options,
    backend_args,
    count_kwargs,
    env_args,
    object_args,
    object_count,
    object_range,
    out_dir,
    positive_int,
    seed_arg,
    size_arg,
    style_arg,
    videos_arg,
)


def _cmd_render(args: argparse.Namespace) -> int:
    import gymnasium as gym
    from tqdm import tqdm

    from fetch_tidy.agents.privileged import GroundTruth
    from fetch_tidy.agents.scripted import HoverAgent
    from fetch_tidy.video import write_mp4

    env = gym.make(
        "FetchTidy-v0",
        render_mode="rgb_array",
        control="ee",
        object_set=args.object_set,
        ycb_dir=args.ycb_dir,
        render_camera=args.camera,
        render_size=args.size,
        **({"max_objects": 8} | count_kwargs(args.n_objects)),
    )
    try:
        options = {"n_objects": args.n_objects} if args.n_objects else None
        obs, info = env.reset(seed=args.seed, options=options)
        truth = GroundTruth.of(env)
        agent = HoverAgent(truth.config.max_objects, truth.config.table.height)
        print(f"object set: {info['object_set']}; objects: {', '.join(truth.names)}")
        t0 = time.perf_counter()

        def frames():
            nonlocal obs
            yield env.render()
            for _ in tqdm(range(args.steps), desc="steps filmed", unit="step"):
                obs, _, terminated, truncated, step_info = env.step(agent.act(obs))
                yield env.render()
                if terminated or truncated:
                    print(f"episode ended early: {step_info.get('unstable', 'terminated')}")
                    break

        n = write_mp4(frames(), args.out, fps=env.metadata["render_fps"])
        print(f"wrote {n} frames ({time.perf_counter() - t0:.1f} s) to {args.out.resolve()}")
    finally:
        env.close()
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    import gymnasium as gym

    from fetch_tidy.agents.privileged import GroundTruth

    env = gym.make("FetchTidy-v0", object_set=args.object_set, ycb_dir=args.ycb_dir, **count_kwargs(args.n_objects))
    try:
        obs, info = env.reset(seed=args.seed, options={"n_objects": args.n_objects} if args.n_objects else None)
        truth = GroundTruth.of(env)
        print(f"object set: {truth.scene.library.describe()}")
        print(f"objects this episode: {', '.join(truth.names)}")
        print(f"cameras: {', '.join(truth.scene.camera_ids)}")
        print(
            f"control: {truth.config.control} at {1 / truth.config.control_dt:.0f} Hz; action space {env.action_space}"
        )
        spaces: Any = env.observation_space
        for k, v in spaces.spaces.items():
            print(f"observation[{k!r}]: {v}")
    finally:
        env.close()
    return 0


def _cmd_benchmark(args: argparse.Namespace) -> int:
    from fetch_tidy.errors import ConfigError
    from fetch_tidy.harness.benchmark import BenchmarkConfig, run_benchmark
    from fetch_tidy.stats import Rate

    if args.suite is not None and args.seed is not None:
        raise ConfigError(f"--suite {args.suite} sets the seeds; give --suite or --seed, not both")
    cfg = BenchmarkConfig(
        agent=args.agent,
        episodes=args.episodes,
        seed=0 if args.seed is None else args.seed,
        objects=args.objects,
        object_set=args.object_set,
        ycb_dir=None if args.ycb_dir is None else str(args.ycb_dir),
        grasp=args.grasp,
        workers=args.workers,
        backend=args.backend,
        address=args.address,
        videos=args.videos[0],
        video_episodes=args.videos[1],
        planner=args.planner,
        object_names=tuple(args.object_names.split(",")) if args.object_names else None,
        style=args.style,
        suite=args.suite,
        options=agent_options(args),
    )
    t0 = time.perf_counter()
    results = run_benchmark(cfg, args.out)
    s = results["summary"]
    r = {k: Rate(v["successes"], v["n"]) for k, v in s["rates"].items()}
    print(
        f"arrangement success {r['arrangement_success']}, object placement {r['object_placement'].format(1)} "
        f"over {s['episodes']} episodes{'' if cfg.suite is None else ' of the ' + cfg.suite + ' suite'}; "
        f"planning median {s['planning_time_median_s'] * 1e3:.1f} ms, "
        f"p95 {s['planning_time_p95_s'] * 1e3:.1f} ms; episode wall time median {s['episode_wall_time_median_s']:.1f} s"
    )
    print(f"tidy (rule-free judge) {s['tidy_rate']:.0%}; failure causes: {s['failure_causes'] or 'none'}")
    if "tidy_near" in r:
        print(f"tidy near where the objects stood (the carry judge, for {cfg.style}) {r['tidy_near']}")
    if "goal_count_consistency" in s:
        print(
            f"goal count-consistent {s['goal_count_consistency']:.0%}; target error median "
            f"{s['target_position_error_median_m'] * 100:.2f} cm"
        )
    print(f"wrote {args.out.resolve()}/results.json, results.md and plots ({time.perf_counter() - t0:.0f} s)")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from fetch_tidy.agents.imagined import ImaginedConfig
    from fetch_tidy.harness.demo import run_demo

    config = ImaginedConfig(style=args.style, **agent_options(args))
    env_kwargs: dict[str, Any] = {
        "object_set": args.object_set,
        "ycb_dir": None if args.ycb_dir is None else str(args.ycb_dir),
        **count_kwargs(args.n_objects),
    }
    from fetch_tidy.scene.tidy import DEFAULT_STYLE, TidyStyle

    if args.style != DEFAULT_STYLE:
        env_kwargs["tidy_style"] = TidyStyle(arrangement=args.style)
    r = run_demo(args.seed, args.n_objects, config, env_kwargs, None if args.no_video else args.out, progress=True)
    print(f"object set: {r.object_set}")
    print(f"objects: {', '.join(r.objects)}")
    repairs = "; ".join(r.goal_fixes) if r.goal_fixes else "none needed"
    held = "holds" if r.goal_count_consistent else "did NOT hold"
    print(f"imagined goal ({config.imaginer}): {held} the table's objects; repairs: {repairs}")
    print(
        f"{'tidy' if r.success else 'NOT tidy'} (the env's goal): {r.placed} of {len(r.objects)} placed; "
        f"rule-free judge: {'tidy' if r.tidy else 'not tidy'}; {r.sim_s:.0f} s simulated, {r.wall_s:.1f} s wall"
    )
    if r.video is not None:
        print(f"wrote {r.video.resolve()} (what the robot saw | imagined goal, then the execution)")
    return 0 if r.success else 1


def _cmd_tidy(args: argparse.Namespace) -> int:
    from fetch_tidy.harness.benchmark import BenchmarkConfig, run_one

    n = args.n_objects
    cfg = BenchmarkConfig(
        agent=args.agent,
        episodes=1,
        seed=0,
        objects=(n, n) if n else (4, 8),
        object_set=args.object_set,
        ycb_dir=None if args.ycb_dir is None else str(args.ycb_dir),
        grasp=args.grasp,
        style=args.style,
        options=agent_options(args),
    )
    t0 = time.perf_counter()
    video = None if args.no_video else str(args.out)
    # Episode "index" args.seed of base seed 0 runs on env seed args.seed.
    rec = run_one(cfg, args.seed, video, progress=True)
    print(f"objects: {', '.join(rec.objects)}")
    print(
        f"{'tidy' if rec.success else 'NOT tidy'}: {sum(rec.placed)} of {rec.n_objects} objects placed, "
        f"{rec.moves} moves, {rec.sim_time_s:.0f} s simulated, {rec.episode_wall_time_s:.1f} s wall"
    )
    if rec.tidy_near is not None and rec.carry_m is not None and rec.canonical_carry_m is not None:
        near = (
            "tidy near where the objects stood"
            if rec.tidy_near
            else "not near: " + "; ".join(rec.not_near_reasons or [])
        )
        print(
            f"carry judge ({args.style}): {near}; carried {100 * rec.carry_m:.0f} cm, the canonical layout "
            f"{100 * rec.canonical_carry_m:.0f} cm"
        )
    for failure in rec.move_failures:
        print(f"  failed move: {failure}")
    if rec.gave_up:
        print(f"  agent stopped: {rec.gave_up}")
    if video:
        print(f"wrote {Path(video).resolve()} ({time.perf_counter() - t0:.0f} s)")
    return 0 if rec.success else 1


def add_parsers(sub: Any) -> None:
    """The episode commands."""
    _render_parser(sub)
    _tidy_parser(sub)
    _benchmark_parser(sub)
    _demo_parser(sub)
    p = sub.add_parser("info", help="describe the env: object set, cameras, spaces")
    env_args(p)
    p.set_defaults(func=_cmd_info)


def _render_parser(sub: Any) -> None:
    p = sub.add_parser("render", help="run an episode headless and write it to an MP4")
    env_args(p)
    p.add_argument("--out", type=MP4, default="out/episode.mp4", help="MP4 to write (default out/episode.mp4)")
    p.add_argument("--steps", type=positive_int, default=150, help="env steps (default 150)")
    p.add_argument("--camera", default="render", help="camera to film (default render)")
    p.add_argument("--size", type=size_arg, default=(640, 480), help="frame size WxH (default 640x480)")
    p.set_defaults(func=_cmd_render)


def _tidy_parser(sub: Any) -> None:
    from fetch_tidy.agents.registry import AGENTS
    from fetch_tidy.agents.skills.pick_place_config import GRASP_MODES

    p = sub.add_parser("tidy", help="tidy one messy table with an agent and film it (MP4)")
    env_args(p)
    p.add_argument("--agent", default="oracle", choices=AGENTS.names(), help="agent (default oracle)")
    p.add_argument("--grasp", default="physical", choices=GRASP_MODES, help="grasping (default physical friction)")
    style_arg(p)
    agent_args(p)
    p.add_argument("--out", type=MP4, default="out/tidy.mp4", help="MP4 to write (default out/tidy.mp4)")
    p.add_argument("--no-video", action="store_true", help="do not render (faster)")
    p.set_defaults(func=_cmd_tidy)


def _benchmark_parser(sub: Any) -> None:
    from fetch_tidy.agents.registry import AGENTS
    from fetch_tidy.agents.skills.pick_place_config import GRASP_MODES
    from fetch_tidy.harness.suites import SUITES
    from fetch_tidy.motion.planner import PLANNERS

    p = sub.add_parser("benchmark", help="run an agent on seeded episodes and report arrangement success")
    p.add_argument("--agent", default="oracle", choices=AGENTS.names(), help="agent to run (default oracle)")
    p.add_argument("--episodes", type=positive_int, default=10, help="episodes (default 10)")
    p.add_argument("--seed", type=seed_arg, default=None, help="base seed; episode i runs on seed*1000+i (default 0)")
    p.add_argument(
        "--suite",
        default=None,
        choices=tuple(SUITES),
        help="a named seed suite instead of --seed: dev (develop and analyse on it) or test (report only)",
    )
    p.add_argument("--objects", type=object_range, default=(4, 8), help="objects per episode, MIN-MAX (default 4-8)")
    object_args(p)
    p.add_argument("--object-names", default=None, help="comma-separated classes to draw from (default: env default)")
    p.add_argument("--grasp", default="physical", choices=GRASP_MODES, help="grasping (default physical friction)")
    p.add_argument("--planner", default="RRTConnect", choices=PLANNERS.names(), help="OMPL planner")
    backend_args(p, "episodes")
    p.add_argument(
        "--videos",
        type=videos_arg,
        default=(0, ()),
        help="film the first K episodes as MP4 (K), or the listed episodes (I,J or one as I,); default none",
    )
    style_arg(p)
    agent_args(p)
    p.add_argument("--out", type=out_dir, default="out/benchmark", help="output folder (default out/benchmark)")
    p.set_defaults(func=_cmd_benchmark)


def _demo_parser(sub: Any) -> None:
    p = sub.add_parser("demo", help="the imagined-goal agent tidies one fresh table: MP4 and the result")
    p.add_argument("--object-set", default="ycb", choices=("ycb",), help="object models (the models learned YCB)")
    p.add_argument("--ycb-dir", type=Path, default=None, help=YCB_DIR_HELP)
    p.add_argument("--seed", type=seed_arg, default=0, help="episode seed")
    p.add_argument("--n-objects", type=object_count, default=None, help="objects on the table, 1-10 (default 4-8)")
    style_arg(p)
    agent_args(p, agents=("imagined",))
    p.add_argument("--out", type=MP4, default="out/demo.mp4", help="MP4 to write (default out/demo.mp4)")
    p.add_argument("--no-video", action="store_true", help="do not film (faster)")
    p.set_defaults(func=_cmd_demo)
