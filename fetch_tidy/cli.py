"""The ``fetch-tidy`` command line: render episodes, fetch YCB assets, describe the env.

The command line is the top of the stack: unlike the library modules of
``fetch_tidy``, it may use ``fetch_tidy.envs`` and ``fetch_tidy.agents``.
"""

from __future__ import annotations

import argparse
import errno
import logging
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

from fetch_tidy.atomic import write_image
from fetch_tidy.errors import ConfigError, FetchTidyError

YCB_DIR_HELP = "YCB folder (default $FETCH_TIDY_YCB_DIR, a download in the cache, else the shipped compact copy)"


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size {text!r}; expected WIDTHxHEIGHT, e.g. 640x480") from None
    if w < 1 or h < 1:
        raise argparse.ArgumentTypeError(f"size {text!r}; both sides must be >= 1")
    return w, h


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = -1
    if v < 0:
        raise argparse.ArgumentTypeError(f"seed {text!r}; expected a whole number >= 0")
    return v


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r}; expected a finite number > 0")
    return v


def _writable(path: Path) -> Path:
    """``path`` if it can be written: its nearest existing folder is a folder we may write into."""
    probe = path.expanduser().absolute()
    while not probe.exists():
        probe = probe.parent
    if probe != path.expanduser().absolute() and not probe.is_dir():
        raise argparse.ArgumentTypeError(f"{path}: {probe} is a file, not a folder")
    folder = probe if probe.is_dir() else probe.parent
    if not os.access(folder, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{path}: cannot write into {folder} (permission denied); choose another path")
    return path


def _out_dir(text: str) -> Path:
    path = _writable(Path(text))
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: exists and is not a folder")
    return path


def _out_file(*suffixes: str) -> Any:
    def parse(text: str) -> Path:
        path = Path(text)
        if path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(
                f"{text}: unknown file type {path.suffix!r}; allowed: {', '.join(suffixes)}"
            )
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text} is a folder; give a file name ending in {suffixes[0]}")
        return _writable(path)

    return parse


_MP4 = _out_file(".mp4")
_IMAGE = _out_file(".png", ".jpg", ".jpeg")


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r}; expected a whole number >= 1")
    return v


def _object_args(p: argparse.ArgumentParser) -> None:
    from fetch_tidy.scene.object_sets import OBJECT_SETS

    p.add_argument("--object-set", default="auto", choices=OBJECT_SETS, help="object models (default auto)")
    p.add_argument("--ycb-dir", type=Path, default=None, help=YCB_DIR_HELP)


def _imagined_args(p: argparse.ArgumentParser) -> None:
    from fetch_tidy.agents.imaginers import IMAGINERS
    from fetch_tidy.scene.tidy import ARRANGEMENTS

    p.add_argument("--imaginer", default="rule", choices=IMAGINERS.names(), help="goal imaginer (default rule)")
    p.add_argument("--style", default="rows", choices=ARRANGEMENTS, help="tidy style asked for (default rows)")


def _env_args(p: argparse.ArgumentParser) -> None:
    _object_args(p)
    p.add_argument("--seed", type=_seed, default=0, help="episode seed")
    p.add_argument("--n-objects", type=_positive, default=None, help="objects on the table (default: drawn from 4-8)")


def _count_kwargs(n_objects: int | None) -> dict[str, Any]:
    """Env settings that admit ``--n-objects K`` (the default range is 4-8)."""
    return {} if n_objects is None else {"min_objects": min(4, n_objects), "max_objects": max(8, n_objects)}


def _cmd_render(args: argparse.Namespace) -> int:
    import gymnasium as gym
    from tqdm import tqdm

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
        **({"max_objects": 8} | _count_kwargs(args.n_objects)),
    )
    try:
        options = {"n_objects": args.n_objects} if args.n_objects else None
        obs, info = env.reset(seed=args.seed, options=options)
        u: Any = env.unwrapped
        agent = HoverAgent(u.config.max_objects, u.config.table.height)
        print(f"object set: {info['object_set']}; objects: {', '.join(u.object_names)}")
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


def _cmd_assets(args: argparse.Namespace) -> int:
    from fetch_tidy.scene.asset_cache import default_cache_dir
    from fetch_tidy.scene.catalog import OBJECT_NAMES
    from fetch_tidy.scene.download import YCB_BASE_URL, download_ycb

    out = args.out or default_cache_dir() / "ycb"
    names = [n for n in args.objects.split(",") if n.strip()] if args.objects is not None else OBJECT_NAMES
    done = download_ycb(out, names, base_url=args.base_url or YCB_BASE_URL, force=args.force)
    print(f"{len(done)} YCB objects in {out.resolve()}; use them with --ycb-dir {out} or FETCH_TIDY_YCB_DIR={out}")
    return 0


def _cmd_assets_compact(args: argparse.Namespace) -> int:
    from fetch_tidy.scene.asset_cache import default_cache_dir
    from fetch_tidy.scene.compact_set import COMPACT_TEXTURE_SIZE, compact_dir, make_compact_set

    out = args.out or compact_dir()
    make_compact_set(args.source, out, default_cache_dir(), texture_size=args.texture_size or COMPACT_TEXTURE_SIZE)
    size = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
    print(f"wrote the compact YCB set ({size / 1e6:.1f} MB) to {out.resolve()}")
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    import gymnasium as gym

    env = gym.make("FetchTidy-v0", object_set=args.object_set, ycb_dir=args.ycb_dir, **_count_kwargs(args.n_objects))
    try:
        obs, info = env.reset(seed=args.seed, options={"n_objects": args.n_objects} if args.n_objects else None)
        u: Any = env.unwrapped
        print(f"object set: {u.scene.library.describe()}")
        print(f"objects this episode: {', '.join(u.object_names)}")
        print(f"cameras: {', '.join(u.scene.camera_ids)}")
        print(f"control: {u.config.control} at {1 / u.config.control_dt:.0f} Hz; action space {env.action_space}")
        for k, v in u.observation_space.spaces.items():
            print(f"observation[{k!r}]: {v}")
    finally:
        env.close()
    return 0


def _range(text: str) -> tuple[int, int]:
    try:
        parts = [int(v) for v in text.split("-")]
    except ValueError:
        parts = []
    if len(parts) == 1:
        parts *= 2
    if len(parts) != 2 or not 1 <= parts[0] <= parts[1] <= 10:
        raise argparse.ArgumentTypeError(f"objects {text!r}; expected MIN-MAX with 1 <= MIN <= MAX <= 10, e.g. 4-8")
    return parts[0], parts[1]


def _videos(text: str) -> tuple[int, tuple[int, ...]]:
    try:
        if "," in text:  # episode indices; one index is written "I,"
            return 0, tuple(int(v) for v in text.split(",") if v)
        count = int(text)
    except ValueError:
        count = -1
    if count < 0:
        raise argparse.ArgumentTypeError(f"videos {text!r}; expected a count K >= 0 or episode indices I,J,...")
    return count, ()


def _cmd_benchmark(args: argparse.Namespace) -> int:
    from fetch_tidy.agents.benchmark import BenchmarkConfig, run_benchmark

    cfg = BenchmarkConfig(
        agent=args.agent,
        episodes=args.episodes,
        seed=args.seed,
        objects=args.objects,
        object_set=args.object_set,
        ycb_dir=None if args.ycb_dir is None else str(args.ycb_dir),
        grasp=args.grasp,
        workers=args.workers,
        videos=args.videos[0],
        video_episodes=args.videos[1],
        planner=args.planner,
        object_names=tuple(args.object_names.split(",")) if args.object_names else None,
        style=args.style,
        imaginer=args.imaginer,
        estimator=args.estimator,
        initial_poses=args.initial_poses,
        depth=not args.no_depth,
    )
    t0 = time.perf_counter()
    results = run_benchmark(cfg, args.out)
    s = results["summary"]
    print(
        f"arrangement success {s['arrangement_success_rate']:.0%}, object placement {s['object_placement_rate']:.1%} "
        f"over {s['episodes']} episodes; planning median {s['planning_time_median_s'] * 1e3:.1f} ms, "
        f"p95 {s['planning_time_p95_s'] * 1e3:.1f} ms; episode wall time median {s['episode_wall_time_median_s']:.1f} s"
    )
    print(f"tidy (rule-free judge) {s['tidy_rate']:.0%}; failure causes: {s['failure_causes'] or 'none'}")
    if "goal_count_consistency" in s:
        print(
            f"goal count-consistent {s['goal_count_consistency']:.0%}; target error median "
            f"{s['target_position_error_median_m'] * 100:.2f} cm"
        )
    print(f"wrote {args.out.resolve()}/results.json, results.md and plots ({time.perf_counter() - t0:.0f} s)")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from fetch_tidy.agents.demo import run_demo
    from fetch_tidy.agents.imagined import ImaginedConfig

    config = ImaginedConfig(imaginer=args.imaginer, style=args.style)
    env_kwargs: dict[str, Any] = {
        "object_set": args.object_set,
        "ycb_dir": None if args.ycb_dir is None else str(args.ycb_dir),
        **_count_kwargs(args.n_objects),
    }
    if args.style != "rows":
        from fetch_tidy.scene.tidy import TidyStyle

        env_kwargs["tidy_style"] = TidyStyle(arrangement=args.style)
    r = run_demo(args.seed, args.n_objects, config, env_kwargs, None if args.no_video else args.out, progress=True)
    print(f"object set: {r.object_set}")
    print(f"objects: {', '.join(r.objects)}")
    repairs = "; ".join(r.goal_fixes) if r.goal_fixes else "none needed"
    held = "holds" if r.goal_count_consistent else "did NOT hold"
    print(f"imagined goal ({args.imaginer}): {held} the table's objects; repairs: {repairs}")
    print(
        f"{'tidy' if r.success else 'NOT tidy'} (the env's goal): {r.placed} of {len(r.objects)} placed; "
        f"rule-free judge: {'tidy' if r.tidy else 'not tidy'}; {r.sim_s:.0f} s simulated, {r.wall_s:.1f} s wall"
    )
    if r.video is not None:
        print(f"wrote {r.video.resolve()} (what the robot saw | imagined goal, then the execution)")
    return 0 if r.success else 1


def _cmd_tidy(args: argparse.Namespace) -> int:
    from fetch_tidy.agents.benchmark import BenchmarkConfig, run_one

    n = args.n_objects
    cfg = BenchmarkConfig(
        agent=args.agent,
        episodes=1,
        seed=0,
        objects=(n, n) if n else (4, 8),
        object_set=args.object_set,
        ycb_dir=None if args.ycb_dir is None else str(args.ycb_dir),
        grasp=args.grasp,
    )
    t0 = time.perf_counter()
    video = None if args.no_video else str(args.out)
    # Episode "index" args.seed of base seed 0 runs on env seed args.seed.
    rec = run_one(cfg, args.seed, video, progress=True)
    placed = sum(rec["placed"])
    print(f"objects: {', '.join(rec['objects'])}")
    print(
        f"{'tidy' if rec['success'] else 'NOT tidy'}: {placed} of {rec['n_objects']} objects placed, "
        f"{rec['moves']} moves, {rec['sim_time_s']:.0f} s simulated, {rec['episode_wall_time_s']:.1f} s wall"
    )
    for failure in rec["move_failures"]:
        print(f"  failed move: {failure}")
    if rec["gave_up"]:
        print(f"  agent stopped: {rec['gave_up']}")
    if video:
        print(f"wrote {Path(video).resolve()} ({time.perf_counter() - t0:.0f} s)")
    return 0 if rec["success"] else 1


def _cmd_data_generate(args: argparse.Namespace) -> int:
    import functools

    from fetch_tidy.data.generate import GenerateConfig, generate
    from fetch_tidy.envs import FetchTidyEnv
    from fetch_tidy.scene.tidy import TidyStyle

    if args.pairs < 1:
        raise FetchTidyError(f"--pairs {args.pairs}; need at least 1")
    cfg = GenerateConfig(
        pairs=args.pairs,
        views=tuple(v for v in args.views.split(",") if v),
        size=args.size,
        seed=args.seed,
        shard_size=args.shard_size,
        workers=args.workers,
    )
    env_kwargs: dict[str, Any] = {
        "object_set": args.object_set,
        "ycb_dir": None if args.ycb_dir is None else str(args.ycb_dir),
        "min_objects": args.objects[0],
        "max_objects": args.objects[1],
        "control": "joint",
        "arm_start": "tucked",
        "tidy_style": TidyStyle(arrangement=args.style),
    }
    env = FetchTidyEnv(**env_kwargs)  # fails here, with its message, on bad settings
    settings = {**env_kwargs, "tidy_style": args.style, "object_set_used": env.scene.library.describe()}
    env.close()
    make_env = functools.partial(FetchTidyEnv, **env_kwargs)
    t0 = time.perf_counter()
    manifest = generate(args.out, cfg, make_env, settings)
    run = manifest["last_run"]
    rate = run["pairs_made"] / max(run["seconds"], 1e-9)
    print(
        f"{cfg.pairs} pairs in {args.out.resolve()} ({run['pairs_made']} made now, {rate:.1f} pairs/s, "
        f"{time.perf_counter() - t0:.0f} s); views {', '.join(cfg.views)} at {cfg.size[0]}x{cfg.size[1]}"
    )
    return 0


def _cmd_data_show(args: argparse.Namespace) -> int:
    from fetch_tidy.data.sheet import contact_sheet

    path = contact_sheet(args.dir, args.out, pairs=args.pairs, view=args.view)
    print(f"wrote {path.resolve()}")
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    import dataclasses

    from fetch_tidy.imagine.stages import trainer_class

    cls = trainer_class(args.stage)
    fields = {f.name for f in dataclasses.fields(cls.config_class)}
    overrides = {k: getattr(args, k) for k in ("steps", "batch", "lr", "view", "seed", "checkpoint_every")}
    overrides = {k: v for k, v in overrides.items() if v is not None}
    if args.no_latent:
        if "lambda_latent" not in fields:
            raise ConfigError(f"--no-latent is an option of the arrange stage, not of {args.stage}")
        overrides["lambda_latent"] = 0.0
    cfg = cls.config_class(**overrides)
    trainer = cls(args.data, args.out, cfg)
    if trainer.step:
        print(f"resuming at step {trainer.step} of {cfg.steps}")
    t0 = time.perf_counter()
    trainer.train()
    last = trainer.log[-1] if trainer.log else {}
    key = cls.curves[0]
    print(
        f"trained {args.stage} to step {trainer.step} in {time.perf_counter() - t0:.0f} s; "
        f"last {key} {last.get(key, float('nan')):.4f}; "
        f"wrote {args.out.resolve()}/checkpoint.pt, losses.json, losses.png"
    )
    return 0


def _cmd_imagine(args: argparse.Namespace) -> int:
    from collections import Counter

    import cv2
    import numpy as np
    from tqdm import tqdm

    from fetch_tidy.agents.imaginers import ImaginerRequest, make_imaginer
    from fetch_tidy.data.sheet import colorize
    from fetch_tidy.envs import FetchTidyEnv
    from fetch_tidy.imagine.metrics import count_objects
    from fetch_tidy.imagine.rule_based import names_of
    from fetch_tidy.scene.tidy import TidyStyle

    kwargs: dict[str, Any] = {
        "object_set": args.object_set,
        "ycb_dir": None if args.ycb_dir is None else str(args.ycb_dir),
    }
    kwargs.update(control="joint", arm_start="tucked", **_count_kwargs(args.n_objects))
    bar = tqdm(total=4, desc="imagine", unit="stage")
    bar.set_postfix_str("building the scene")
    env = FetchTidyEnv(**kwargs, tidy_style=TidyStyle(arrangement=args.style))
    imaginer: Any = None
    try:
        options = {"n_objects": args.n_objects} if args.n_objects else None
        bar.update()
        bar.set_postfix_str("dropping the objects")
        env.reset(seed=args.seed, options=options)
        bar.update()
        bar.set_postfix_str(f"loading {args.imaginer}")
        imaginer = make_imaginer(args.imaginer, ImaginerRequest(args.weights, args.style, kwargs))
        bar.update()
        bar.set_postfix_str("imagining the tidy table")
        w, h = imaginer.size
        rgb = env.render_images("top", w, h, ("rgb",))["rgb"]
        t0 = time.perf_counter()
        goal = imaginer.imagine(rgb)
        ms = (time.perf_counter() - t0) * 1000
        truth = Counter(env.object_names)
        bar.update()
    finally:
        bar.close()
        env.close()
        if imaginer is not None:
            imaginer.close()
    strip = np.concatenate([rgb, colorize(goal.semantic_mask), colorize(goal.tidy_mask), goal.tidy_rgb], axis=1)
    strip = cv2.resize(strip, (strip.shape[1] * 3, strip.shape[0] * 3), interpolation=cv2.INTER_NEAREST)
    write_image(args.out, strip)
    imagined = Counter(names_of(count_objects(goal.tidy_mask, imaginer.object_area), 99))
    print(f"on the table: {', '.join(f'{n} x{k}' for n, k in sorted(truth.items()))}")
    listed = ", ".join(f"{n} x{k}" for n, k in sorted(imagined.items()))
    print(f"imagined ({args.imaginer}, {args.style}, {ms:.0f} ms): {listed}")
    print("the imagined tidy table holds exactly these objects" if imagined == truth else "object counts DIFFER")
    print(f"wrote {args.out.resolve()} (input | segmentation | imagined tidy mask | imagined tidy RGB)")
    return 0 if imagined == truth else 1


def _cmd_export(args: argparse.Namespace) -> int:
    from fetch_tidy.imagine.export import export_weights

    path = export_weights(args.run, args.out)
    print(f"wrote {path.resolve()} ({path.stat().st_size / 1e6:.2f} MB)")
    return 0


def _cmd_evaluate_imagine(args: argparse.Namespace) -> int:
    from fetch_tidy.agents.imaginers import IMAGINERS, ImaginerRequest, make_imaginer
    from fetch_tidy.data.shards import read_manifest
    from fetch_tidy.imagine.evaluate import evaluate

    names = [m for m in args.imaginers.split(",") if m]
    unknown = [m for m in names if m not in IMAGINERS.names()]
    if unknown or not names:
        raise ConfigError(f"--imaginers {args.imaginers!r}; allowed: {', '.join(IMAGINERS.names())}")
    manifest = read_manifest(args.data[0])
    env = {k: v for k, v in manifest["env"].items() if k in ("object_set", "ycb_dir", "min_objects", "max_objects")}
    if args.ycb_dir is not None:
        env["ycb_dir"] = str(args.ycb_dir)
    w, h = manifest["generation"]["size"]
    request = ImaginerRequest(
        args.weights, env=env, view=args.view, size=(int(w), int(h)), max_objects=int(env.get("max_objects", 8))
    )
    imaginers = {m: make_imaginer(m, request) for m in names}
    command = "fetch-tidy " + " ".join(sys.argv[1:])
    areas = next(iter(imaginers.values())).object_area
    try:
        results = evaluate(
            args.data,
            args.out,
            imaginers,
            areas=areas,
            view=args.view,
            limit=args.limit,
            latency_images=args.latency_images,
            command=command,
        )
    finally:
        for imaginer in imaginers.values():
            imaginer.close()
    print((args.out / "results.md").read_text())
    n = next(iter(results["summary"].values()))["scenes"]
    print(f"{n} test scenes; wrote {args.out.resolve()}/results.json, results.md, fig18_rgb.png, fig19_masks.png")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``fetch-tidy``."""
    parser = argparse.ArgumentParser(prog="fetch-tidy", description=__doc__)
    parser.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("render", help="run an episode headless and write it to an MP4")
    _env_args(p)
    p.add_argument("--out", type=_MP4, default="out/episode.mp4", help="MP4 to write (default out/episode.mp4)")
    p.add_argument("--steps", type=_positive, default=150, help="env steps (default 150)")
    p.add_argument("--camera", default="render", help="camera to film (default render)")
    p.add_argument("--size", type=_size, default=(640, 480), help="frame size WxH (default 640x480)")
    p.set_defaults(func=_cmd_render)

    p = sub.add_parser("assets", help="download assets")
    asub = p.add_subparsers(dest="asset", required=True)
    y = asub.add_parser("ycb", help="download the official YCB google_16k meshes of the ten objects")
    y.add_argument("--out", type=Path, default=None, help="folder (default: the fetch-tidy cache, found automatically)")
    y.add_argument("--objects", default=None, help="comma-separated object names (default: all ten)")
    y.add_argument("--base-url", default=None, help="mirror of the YCB archives (http:// or file://)")
    y.add_argument("--force", action="store_true", help="download again even if present")
    y.set_defaults(func=_cmd_assets)
    c = asub.add_parser("compact", help="make the compact copy of the ten YCB objects shipped in the package")
    c.add_argument("--from", dest="source", type=Path, required=True, help="a full YCB folder (either layout)")
    c.add_argument("--out", type=Path, default=None, help="folder to write (default: the package's assets/ycb)")
    c.add_argument("--texture-size", type=_positive, default=None, help="longest texture side, px (default 512)")
    c.set_defaults(func=_cmd_assets_compact)

    from fetch_tidy.agents.estimators import ESTIMATORS
    from fetch_tidy.agents.imagined import INITIAL_POSES
    from fetch_tidy.agents.imaginers import IMAGINERS
    from fetch_tidy.agents.pick_place import GRASP_MODES
    from fetch_tidy.agents.registry import AGENTS
    from fetch_tidy.motion.planner import PLANNERS

    p = sub.add_parser("tidy", help="tidy one messy table with an agent and film it (MP4)")
    _env_args(p)
    p.add_argument("--agent", default="oracle", choices=AGENTS.names(), help="agent (default oracle)")
    p.add_argument("--grasp", default="physical", choices=GRASP_MODES, help="grasping (default physical friction)")
    p.add_argument("--out", type=_MP4, default="out/tidy.mp4", help="MP4 to write (default out/tidy.mp4)")
    p.add_argument("--no-video", action="store_true", help="do not render (faster)")
    p.set_defaults(func=_cmd_tidy)

    p = sub.add_parser("benchmark", help="run an agent on seeded episodes and report arrangement success")
    p.add_argument("--agent", default="oracle", choices=AGENTS.names(), help="agent to run (default oracle)")
    p.add_argument("--episodes", type=_positive, default=10, help="episodes (default 10)")
    p.add_argument("--seed", type=_seed, default=0, help="base seed; episode i runs on seed*1000+i (default 0)")
    p.add_argument("--objects", type=_range, default=(4, 8), help="objects per episode, MIN-MAX (default 4-8)")
    _object_args(p)
    p.add_argument("--object-names", default=None, help="comma-separated classes to draw from (default: env default)")
    p.add_argument("--grasp", default="physical", choices=GRASP_MODES, help="grasping (default physical friction)")
    p.add_argument("--planner", default="RRTConnect", choices=tuple(PLANNERS), help="OMPL planner")
    p.add_argument("--workers", type=_positive, default=1, help="parallel worker processes (default 1)")
    p.add_argument(
        "--videos",
        type=_videos,
        default=(0, ()),
        help="film the first K episodes as MP4 (K), or the listed episodes (I,J or one as I,); default none",
    )
    _imagined_args(p)
    p.add_argument(
        "--estimator", default="geometric", choices=ESTIMATORS.names(), help="pose estimator (imagined agent)"
    )
    p.add_argument(
        "--initial-poses",
        default="perceived",
        choices=INITIAL_POSES,
        help="imagined agent: initial object poses from the camera (default) or the simulator (privileged)",
    )
    p.add_argument("--no-depth", action="store_true", help="imagined agent: poses from the RGB masks only")
    p.add_argument("--out", type=_out_dir, default="out/benchmark", help="output folder (default out/benchmark)")
    p.set_defaults(func=_cmd_benchmark)

    p = sub.add_parser("demo", help="the imagined-goal agent tidies one fresh table: MP4 and the result")
    p.add_argument("--object-set", default="ycb", choices=("ycb",), help="object models (the models learned YCB)")
    p.add_argument("--ycb-dir", type=Path, default=None, help=YCB_DIR_HELP)
    p.add_argument("--seed", type=_seed, default=0, help="episode seed")
    p.add_argument("--n-objects", type=_positive, default=None, help="objects on the table (default: drawn from 4-8)")
    _imagined_args(p)
    p.add_argument("--out", type=_MP4, default="out/demo.mp4", help="MP4 to write (default out/demo.mp4)")
    p.add_argument("--no-video", action="store_true", help="do not film (faster)")
    p.set_defaults(func=_cmd_demo)

    from fetch_tidy.scene.tidy import ARRANGEMENTS

    p = sub.add_parser("data", help="the paired messy/tidy scene dataset")
    dsub = p.add_subparsers(dest="data_command", required=True)
    g = dsub.add_parser("generate", help="render messy scenes and their tidy twins into a sharded dataset")
    g.add_argument("--out", type=_out_dir, required=True, help="dataset folder (a rerun resumes it)")
    g.add_argument("--pairs", type=int, required=True, help="messy/tidy pairs")
    g.add_argument("--views", default="head,front,left,top,right", help="cameras, comma-separated")
    g.add_argument("--size", type=_size, default=(128, 96), help="image size WxH (default 128x96, the training size)")
    g.add_argument("--seed", type=_seed, default=0, help="base seed (default 0)")
    _object_args(g)
    g.add_argument("--objects", type=_range, default=(4, 8), help="objects per scene, MIN-MAX (default 4-8)")
    g.add_argument("--workers", type=_positive, default=1, help="parallel worker processes (default 1)")
    g.add_argument("--style", default="rows", choices=ARRANGEMENTS, help="tidy style of the tidy scenes (default rows)")
    g.add_argument("--shard-size", type=_positive, default=50, help="pairs per shard file (default 50)")
    g.set_defaults(func=_cmd_data_generate)
    sh = dsub.add_parser("show", help="contact sheet: messy RGB | mask | tidy RGB | mask")
    sh.add_argument("dir", type=Path, help="dataset folder")
    sh.add_argument("--out", type=_IMAGE, default="out/pairs.png", help="PNG to write (default out/pairs.png)")
    sh.add_argument("--pairs", type=_positive, default=6, help="pairs to show (default 6)")
    sh.add_argument("--view", default=None, help="camera (default: the dataset's first view)")
    sh.set_defaults(func=_cmd_data_show)

    p = sub.add_parser("train", help="train a goal-imagination stage or baseline (resumes from --out's checkpoint)")
    tsub = p.add_subparsers(dest="stage", required=True)
    from fetch_tidy.imagine.stages import STAGE_HELP

    for stage, text in STAGE_HELP.items():
        t = tsub.add_parser(stage, help=text)
        t.add_argument("--data", type=Path, nargs="+", required=True, help="dataset folder(s), one per tidy style")
        t.add_argument("--out", type=_out_dir, required=True, help="run folder: checkpoint, loss log and curves")
        t.add_argument("--steps", type=_positive, default=None, help="training steps (default: the stage's)")
        t.add_argument("--batch", type=_positive, default=None, help="batch size (default 8)")
        t.add_argument("--lr", type=_positive_float, default=None, help="learning rate (default: the stage's)")
        t.add_argument("--view", default=None, help="camera of the training images (default top)")
        t.add_argument("--seed", type=_seed, default=None, help="seed (default 0)")
        t.add_argument("--checkpoint-every", type=_positive, default=None, help="steps between checkpoints")
        t.add_argument(
            "--no-latent", action="store_true", help="arrange only: the ablation without the structural loss"
        )
        t.set_defaults(func=_cmd_train)

    p = sub.add_parser("imagine", help="imagine the tidy goal of a fresh messy scene (top camera) and write a PNG")
    _env_args(p)
    p.add_argument(
        "--imaginer", "--method", default="ours", choices=IMAGINERS.names(), help="goal imaginer (default ours)"
    )
    p.add_argument("--style", default="rows", help="tidy style (default rows)")
    p.add_argument("--weights", type=Path, default=None, help="folder of weights files (default: the shipped ones)")
    p.add_argument("--out", type=_IMAGE, default="out/imagine.png", help="PNG (default out/imagine.png)")
    p.set_defaults(func=_cmd_imagine)

    p = sub.add_parser("export", help="write a training run's inference network as a weights file")
    p.add_argument("run", type=Path, help="training run folder (fetch-tidy train ... --out RUN)")
    p.add_argument("--out", type=_out_file(".pt"), required=True, help="weights file to write, e.g. weights/arrange.pt")
    p.set_defaults(func=_cmd_export)

    p = sub.add_parser("evaluate", help="measure goal imagination on a dataset's test split")
    esub = p.add_subparsers(dest="what", required=True)
    e = esub.add_parser("imagine", help="every method side by side: masks, counts, centroids, PSNR/SSIM, latency")
    e.add_argument("--data", type=Path, nargs="+", required=True, help="dataset folder(s), one per tidy style")
    e.add_argument("--out", type=_out_dir, required=True, help="folder for results.json, results.md and figures")
    e.add_argument("--weights", type=Path, default=None, help="folder of weights files (default: the shipped ones)")
    e.add_argument(
        "--imaginers",
        "--methods",
        default="ours,no_latent,pix2pix,cyclegan,rule",
        help="comma-separated (default: all)",
    )
    e.add_argument("--view", default="top", help="camera (default top, what the models learned)")
    e.add_argument("--limit", type=_positive, default=None, help="test pairs per dataset (default: all)")
    e.add_argument("--latency-images", type=int, default=20, help="images timed one by one per method (default 20)")
    e.add_argument(
        "--ycb-dir", type=Path, default=None, help="YCB folder for the rule-based drawer (default: the dataset's)"
    )
    e.set_defaults(func=_cmd_evaluate_imagine)

    p = sub.add_parser("info", help="describe the env: object set, cameras, spaces")
    _env_args(p)
    p.set_defaults(func=_cmd_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``fetch-tidy`` command."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s"
    )
    import fetch_tidy  # noqa: F401  (registers the envs)

    try:
        return int(args.func(args))
    except FetchTidyError as exc:
        print(f"fetch-tidy: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("fetch-tidy: interrupted; files written so far are whole, and rerunning resumes", file=sys.stderr)
        return 130
    except OSError as exc:
        where = f" ({exc.filename})" if exc.filename else ""
        if exc.errno in (errno.ENOSPC, errno.EDQUOT):
            print(
                f"fetch-tidy: error: the disk is full{where}; free space and rerun (finished work is kept)",
                file=sys.stderr,
            )
            return 1
        if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOTDIR, errno.EISDIR, errno.ENOENT):
            print(f"fetch-tidy: error: {exc.strerror}{where}; choose a path you can write", file=sys.stderr)
            return 2
        print(f"fetch-tidy: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
