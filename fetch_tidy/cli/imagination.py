"""``fetch-tidy train | imagine | export | evaluate imagine``: goal imagination."""

from __future__ import annotations

import argparse
import functools
import sys
import time
from pathlib import Path
from typing import Any

from fetch_tidy.atomic import write_image
from fetch_tidy.cli.args import (
    IMAGE,
    backend_args,
    count_kwargs,
    env_args,
    non_negative_float,
    non_negative_int,
    out_dir,
    out_file,
    positive_float,
    positive_int,
    seed_arg,
)
from fetch_tidy.errors import ConfigError


def _cmd_train(args: argparse.Namespace) -> int:
    import dataclasses

    from fetch_tidy.imagine.training.stages import trainer_class

    cls = trainer_class(args.stage)
    fields = {f.name for f in dataclasses.fields(cls.config_class)}
    overrides = {k: getattr(args, k) for k in ("steps", "batch", "lr", "view", "seed", "checkpoint_every")}
    overrides = {k: v for k, v in overrides.items() if v is not None}
    if args.balance_parts:
        overrides["balance_parts"] = True
    if args.resume_from is not None:
        from fetch_tidy.imagine.weights import SHIPPED

        shipped = SHIPPED / (cls.shipped_file or f"{args.stage}.pt")
        path = shipped if str(args.resume_from) == "shipped" else args.resume_from
        overrides["init_from"] = str(Path(path).resolve())
    for flag in ("fresh_placer", "line_order", "packing"):
        if getattr(args, flag):
            if flag not in fields:
                name = "--" + flag.replace("_", "-")
                raise ConfigError(f"{name} is an option of the arrange, place and pack stages, not of {args.stage}")
            overrides[flag] = True
    if args.fresh_placer and args.resume_from is None:
        raise ConfigError("--fresh-placer keeps the generator of --resume-from: give it (e.g. shipped)")
    if args.no_latent:
        if "lambda_latent" not in fields:
            raise ConfigError(f"--no-latent is an option of the arrange stage, not of {args.stage}")
        overrides["lambda_latent"] = 0.0
    if args.separation_weight is not None:
        if "separation_weight" not in fields:
            raise ConfigError(f"--separation-weight is an option of the arrange stage, not of {args.stage}")
        overrides["separation_weight"] = args.separation_weight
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

    from fetch_tidy.data.sheet import colorize
    from fetch_tidy.envs import FetchTidyEnv
    from fetch_tidy.imagine.imaginers import ImaginerRequest, make_imaginer
    from fetch_tidy.imagine.rule_based import names_of
    from fetch_tidy.scene.tidy import TidyStyle

    kwargs: dict[str, Any] = {
        "object_set": args.object_set,
        "ycb_dir": None if args.ycb_dir is None else str(args.ycb_dir),
    }
    kwargs.update(control="joint", arm_start="tucked", **count_kwargs(args.n_objects))
    bar = tqdm(total=4, desc="imagine", unit="stage")
    bar.set_postfix_str("building the scene")
    env: Any = None
    imaginer: Any = None
    try:
        env = FetchTidyEnv(**kwargs, tidy_style=TidyStyle(arrangement=args.style))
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
        if env is not None:
            env.close()
        if imaginer is not None:
            imaginer.close()
    strip = np.concatenate([rgb, colorize(goal.semantic_mask), colorize(goal.tidy_mask), goal.tidy_rgb], axis=1)
    strip = cv2.resize(strip, (strip.shape[1] * 3, strip.shape[0] * 3), interpolation=cv2.INTER_NEAREST)
    write_image(args.out, strip)
    imagined = Counter(names_of(imaginer.counter.count(goal.tidy_mask)[0], 99))
    print(f"on the table: {', '.join(f'{n} x{k}' for n, k in sorted(truth.items()))}")
    listed = ", ".join(f"{n} x{k}" for n, k in sorted(imagined.items()))
    print(f"imagined ({args.imaginer}, {args.style}, {ms:.0f} ms): {listed}")
    print("the imagined tidy table holds exactly these objects" if imagined == truth else "object counts DIFFER")
    print(f"wrote {args.out.resolve()} (input | segmentation | imagined tidy mask | imagined tidy RGB)")
    return 0 if imagined == truth else 1


def _cmd_export(args: argparse.Namespace) -> int:
    from fetch_tidy.imagine.training.export import export_weights

    path = export_weights(args.run, args.out)
    print(f"wrote {path.resolve()} ({path.stat().st_size / 1e6:.2f} MB)")
    return 0


def _cmd_evaluate_imagine(args: argparse.Namespace) -> int:
    from fetch_tidy.data.shards import read_manifest
    from fetch_tidy.imagine.evaluation.evaluate import evaluate
    from fetch_tidy.imagine.imaginers import IMAGINERS, ImaginerRequest
    from fetch_tidy.parallel import BackendConfig

    names = [m for m in args.imaginers.split(",") if m]
    unknown = [m for m in names if m not in IMAGINERS.names()]
    if unknown or not names:
        raise ConfigError(f"--imaginers {args.imaginers!r}; allowed: {', '.join(IMAGINERS.names())}")
    manifests = [read_manifest(d) for d in args.data]
    manifest = manifests[0]
    env = {k: v for k, v in manifest["env"].items() if k in ("object_set", "ycb_dir")}
    # The rule imaginer's drawing holds as many objects as the fullest set's tables.
    env["min_objects"] = min(int(m["env"].get("min_objects", 1)) for m in manifests)
    env["max_objects"] = max(int(m["env"].get("max_objects", 8)) for m in manifests)
    if args.ycb_dir is not None:
        env["ycb_dir"] = str(args.ycb_dir)
    w, h = manifest["generation"]["size"]
    request = ImaginerRequest(
        args.weights,
        env=env,
        view=args.view,
        size=(int(w), int(h)),
        max_objects=int(env.get("max_objects", 8)),
        counter=args.counter,
    )
    command = "fetch-tidy " + " ".join(sys.argv[1:])
    reading = _final_reading(args, names) if args.final else None
    shapes = _object_models(env) if args.read_goals else None
    backend = BackendConfig(args.backend, args.workers, args.address)
    results = evaluate(
        args.data,
        args.out,
        functools.partial(build_imaginers, tuple(names), request),
        view=args.view,
        final=args.final,
        limit=args.limit,
        latency_images=args.latency_images,
        command=command,
        shapes=shapes,
        backend=backend,
        gpus_per_task=args.gpus_per_task,
    )
    table = (args.out / "results.md").read_text()
    print(table)
    n = next(iter(results["summary"].values()))["scenes"]
    what = "test" if args.final else "validation"
    print(f"{n} {what} scenes; wrote {args.out.resolve()}/results.json, results.md, fig18_rgb.png, fig19_masks.png")
    if reading is not None:
        from fetch_tidy.data.generate import remake_command
        from fetch_tidy.imagine.evaluation.test_set import log_reading

        key, weights, sets, commit = reading
        made = [remake_command(r) for r in sets]
        path = log_reading(args.log, key, command, weights, sets, table, results["versions"], made, commit=commit)
        print(f"logged this final evaluation in {path.resolve()} (key {key})")
    return 0


def build_imaginers(names: tuple[str, ...], request: Any) -> dict[str, Any]:
    """The imaginers ``names``, each made for ``request`` (an ``ImaginerRequest``): what every process
    that scores a chunk of ``evaluate imagine`` builds."""
    from fetch_tidy.imagine.imaginers import make_imaginer

    return {m: make_imaginer(m, request) for m in names}


def _object_models(env_settings: dict[str, Any]) -> dict[str, Any]:
    """The object models (hull points per class) of the datasets' object set, as the robot knows them."""
    from fetch_tidy.envs import FetchTidyEnv
    from fetch_tidy.perception.geometric import model_shapes

    env = FetchTidyEnv(**env_settings)
    try:
        return model_shapes(env.scene)
    finally:
        env.close()


def _final_reading(args: argparse.Namespace, names: list[str]) -> tuple[str, dict[str, str], dict[str, str], str]:
    """(key, weights digests, test-set digests, commit) of a final evaluation, refused if the log holds
    it already; the commit is read now, before the reading writes its results into the tree."""
    from fetch_tidy.imagine.evaluation.test_set import (
        FrozenTestSet,
        check_unread,
        reading_key,
        set_digest,
        source_commit,
        weights_digests,
    )
    from fetch_tidy.imagine.weights import SHIPPED

    if args.limit is not None:
        raise ConfigError("--final measures every pair of each test set; leave out --limit")
    for root in args.data:
        FrozenTestSet(root)  # a train set is refused here, before any model is built
    weights = weights_digests(args.weights or SHIPPED)
    sets = {str(r): set_digest(r) for r in args.data}
    key = reading_key(weights, list(sets.values()), names)
    check_unread(args.log, key)
    return key, weights, sets, source_commit()


def add_parsers(sub: Any) -> None:
    """The goal-imagination commands."""
    _train_parser(sub)
    _imagine_parser(sub)
    _export_parser(sub)
    _evaluate_parser(sub)


def _train_parser(sub: Any) -> None:
    p = sub.add_parser("train", help="train a goal-imagination stage or baseline (resumes from --out's checkpoint)")
    tsub = p.add_subparsers(dest="stage", required=True)
    from fetch_tidy.imagine.training.stages import STAGES

    for stage in STAGES.names():
        t = tsub.add_parser(stage, help=STAGES.get(stage).help)
        t.add_argument("--data", type=Path, nargs="+", required=True, help="dataset folder(s), one per tidy style")
        t.add_argument("--out", type=out_dir, required=True, help="run folder: checkpoint, loss log and curves")
        t.add_argument("--steps", type=positive_int, default=None, help="training steps (default: the stage's)")
        t.add_argument("--batch", type=positive_int, default=None, help="batch size (default 8)")
        t.add_argument("--lr", type=positive_float, default=None, help="learning rate (default: the stage's)")
        t.add_argument("--view", default=None, help="camera of the training images (default top)")
        t.add_argument("--seed", type=seed_arg, default=None, help="seed (default 0)")
        t.add_argument("--checkpoint-every", type=positive_int, default=None, help="steps between checkpoints")
        t.add_argument(
            "--no-latent", action="store_true", help="arrange only: the ablation without the structural loss"
        )
        t.add_argument(
            "--separation-weight",
            type=non_negative_float,
            default=None,
            help="arrange only: extra weight of the pixels between neighbours of one class in the supervised "
            "loss (U-Net's border weight; default 0)",
        )
        t.add_argument(
            "--fresh-placer",
            action="store_true",
            help="arrange and place: a new placer (this version's settings) in front of --resume-from's generator",
        )
        t.add_argument(
            "--line-order",
            action="store_true",
            help="arrange and place: a placer that learns an order key per style and class (with --fresh-placer "
            "when resuming from a placer without one)",
        )
        t.add_argument(
            "--packing",
            action="store_true",
            help="arrange and place: the arranger also fits a line packing to each line style of --data "
            "(places that hold for any object count; the pack stage fits it alone)",
        )
        t.add_argument(
            "--balance-parts",
            action="store_true",
            help="draw examples from the --data folders equally often (a small new-style set beside the old ones)",
        )
        t.add_argument(
            "--resume-from",
            type=Path,
            default=None,
            help="a weights file to start from (fine-tuning, e.g. on a new tidy style: its style inputs are "
            "added); 'shipped' for the shipped one of this stage",
        )
        t.set_defaults(func=_cmd_train)


def _imagine_parser(sub: Any) -> None:
    from fetch_tidy.imagine.imaginers import IMAGINERS
    from fetch_tidy.scene.tidy import DEFAULT_STYLE

    p = sub.add_parser("imagine", help="imagine the tidy goal of a fresh messy scene (top camera) and write a PNG")
    env_args(p)
    p.add_argument(
        "--imaginer", "--method", default="ours", choices=IMAGINERS.names(), help="goal imaginer (default ours)"
    )
    p.add_argument("--style", default=DEFAULT_STYLE, help=f"tidy style (default {DEFAULT_STYLE})")
    p.add_argument("--weights", type=Path, default=None, help="folder of weights files (default: the shipped ones)")
    p.add_argument("--out", type=IMAGE, default="out/imagine.png", help="PNG (default out/imagine.png)")
    p.set_defaults(func=_cmd_imagine)


def _export_parser(sub: Any) -> None:
    p = sub.add_parser("export", help="write a training run's inference network as a weights file")
    p.add_argument("run", type=Path, help="training run folder (fetch-tidy train ... --out RUN)")
    p.add_argument("--out", type=out_file(".pt"), required=True, help="weights file to write, e.g. weights/arrange.pt")
    p.set_defaults(func=_cmd_export)


def _evaluate_parser(sub: Any) -> None:
    from fetch_tidy.imagine.counters import COUNTERS

    p = sub.add_parser("evaluate", help="measure goal imagination on val splits, or (--final) frozen test sets")
    esub = p.add_subparsers(dest="what", required=True)
    e = esub.add_parser("imagine", help="every method side by side: masks, counts, centroids, PSNR/SSIM, latency")
    e.add_argument("--data", type=Path, nargs="+", required=True, help="dataset folder(s), one per tidy style")
    e.add_argument("--out", type=out_dir, required=True, help="folder for results.json, results.md and figures")
    e.add_argument("--weights", type=Path, default=None, help="folder of weights files (default: the shipped ones)")
    e.add_argument(
        "--imaginers",
        "--methods",
        default="ours,no_latent,pix2pix,cyclegan,rule",
        help="comma-separated (default: all)",
    )
    e.add_argument("--view", default="top", help="camera (default top, what the models learned)")
    e.add_argument(
        "--counter",
        default="learned",
        choices=COUNTERS,
        help="how objects are counted, by the imaginers and in the count consistency: learned (the instance "
        "stage) or components (connected components, the baseline, also reported beside); default learned",
    )
    e.add_argument("--limit", type=positive_int, default=None, help="pairs per dataset (default: all)")
    e.add_argument(
        "--final",
        action="store_true",
        help="measure on frozen test sets (data generate --role test), once per model, and log it; "
        "without it, the val split of train sets",
    )
    e.add_argument(
        "--log",
        type=Path,
        default=Path("benchmarks/IMAGINE_TEST_LOG.md"),
        help="log of final evaluations (default benchmarks/IMAGINE_TEST_LOG.md)",
    )
    e.add_argument(
        "--latency-images", type=non_negative_int, default=20, help="images timed one by one per method (default 20)"
    )
    e.add_argument(
        "--read-goals",
        action="store_true",
        help="also read each imagined goal as the robot does and judge it: tidy by the rule-free judge, "
        "and at the true tidy poses (some 0.1-0.5 s a scene)",
    )
    e.add_argument(
        "--ycb-dir", type=Path, default=None, help="YCB folder for the rule-based drawer (default: the dataset's)"
    )
    backend_args(e, "chunks of 64 scenes")
    e.add_argument(
        "--gpus-per-task",
        type=non_negative_float,
        default=0.0,
        help="GPUs each chunk asks Ray for (default 0: CPU); a learned imaginer runs on a GPU its task sees",
    )
    e.set_defaults(func=_cmd_evaluate_imagine)
