"""``fetch-tidy data generate | show``: the paired messy/tidy dataset."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from fetch_tidy.cli.args import (
    IMAGE,
    backend_args,
    object_args,
    object_range,
    out_dir,
    positive_int,
    seed_arg,
    size_arg,
)
from fetch_tidy.errors import FetchTidyError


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
        role=args.role,
        multisets=args.multisets,
        backend=args.backend,
        address=args.address,
    )
    env_kwargs: dict[str, Any] = {
        "object_set": args.object_set,
        "ycb_dir": None if args.ycb_dir is None else str(args.ycb_dir),
        "min_objects": args.objects[0],
        "max_objects": args.objects[1],
        "control": "joint",
        "arm_start": "tucked",
        "tidy_style": TidyStyle(arrangement=args.style, gap=args.gap),
    }
    env = FetchTidyEnv(**env_kwargs)  # fails here, with its message, on bad settings
    settings = {**env_kwargs, "tidy_style": args.style, "object_set_used": env.scene.library.describe()}
    if args.gap != TidyStyle().gap:
        settings["tidy_gap"] = args.gap
    env.close()
    make_env = functools.partial(FetchTidyEnv, **env_kwargs)
    t0 = time.perf_counter()
    manifest = generate(args.out, cfg, make_env, settings)
    run = manifest["last_run"]
    rate = run["pairs_made"] / max(run["seconds"], 1e-9)
    print(
        f"{cfg.pairs} pairs in {args.out.resolve()} ({run['pairs_made']} made now, {rate:.1f} pairs/s, "
        f"{time.perf_counter() - t0:.0f} s); views {', '.join(cfg.views)} at {cfg.size[0]}x{cfg.size[1]}; "
        f"role {cfg.role}, multisets {cfg.multisets}; on {_ran_on(run)}"
    )
    return 0


def _ran_on(run: dict[str, Any]) -> str:
    return f"{run['backend']} ({run['nodes']} node{'s' if run['nodes'] != 1 else ''}, {run['cpus']:g} CPUs)"


def _cmd_data_show(args: argparse.Namespace) -> int:
    from fetch_tidy.data.generate import remake_command
    from fetch_tidy.data.sheet import contact_sheet

    path = contact_sheet(args.dir, args.out, pairs=args.pairs, view=args.view)
    print(f"wrote {path.resolve()}; the set was made with:\n  {remake_command(args.dir)}")
    return 0


def add_parsers(sub: Any) -> None:
    """The dataset commands."""
    from fetch_tidy.data.protocol import MULTISETS, ROLES
    from fetch_tidy.scene.tidy import DEFAULT_STYLE, STYLES

    p = sub.add_parser("data", help="the paired messy/tidy scene dataset")
    dsub = p.add_subparsers(dest="data_command", required=True)
    g = dsub.add_parser("generate", help="render messy scenes and their tidy twins into a sharded dataset")
    g.add_argument("--out", type=out_dir, required=True, help="dataset folder (a rerun resumes it)")
    g.add_argument("--pairs", type=int, required=True, help="messy/tidy pairs")
    g.add_argument("--views", default="head,front,left,top,right", help="cameras, comma-separated")
    g.add_argument("--size", type=size_arg, default=(128, 96), help="image size WxH (default 128x96)")
    g.add_argument("--seed", type=seed_arg, default=0, help="base seed (default 0)")
    object_args(g)
    g.add_argument("--objects", type=object_range, default=(4, 8), help="objects per scene, MIN-MAX (default 4-8)")
    backend_args(g, "shards")
    g.add_argument(
        "--style",
        default=DEFAULT_STYLE,
        choices=STYLES.names(),
        help=f"tidy style of the tidy scenes (default {DEFAULT_STYLE})",
    )
    g.add_argument(
        "--role",
        default="train",
        choices=ROLES,
        help="train (learned from, chosen on: train and val splits) or test (a frozen set from its own seed "
        "stream, read only by `evaluate imagine --final`); default train",
    )
    g.add_argument(
        "--multisets",
        default="all",
        choices=MULTISETS,
        help="object multisets: all, seen (never one held out of training) or unseen (only held-out ones); default all",
    )
    g.add_argument(
        "--gap",
        type=float,
        default=0.03,
        help="metres between neighbours of one class in the tidy scenes (default 0.03; 0 makes them touch)",
    )
    g.add_argument("--shard-size", type=positive_int, default=50, help="pairs per shard file (default 50)")
    g.set_defaults(func=_cmd_data_generate)
    sh = dsub.add_parser("show", help="contact sheet: messy RGB | mask | tidy RGB | mask")
    sh.add_argument("dir", type=Path, help="dataset folder")
    sh.add_argument("--out", type=IMAGE, default="out/pairs.png", help="PNG to write (default out/pairs.png)")
    sh.add_argument("--pairs", type=positive_int, default=6, help="pairs to show (default 6)")
    sh.add_argument("--view", default=None, help="camera (default: the dataset's first view)")
    sh.set_defaults(func=_cmd_data_show)
