"""Argument types and shared argument groups of the ``fetch-tidy`` command line."""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

YCB_DIR_HELP = "YCB folder (default $FETCH_TIDY_YCB_DIR, a download in the cache, else the shipped compact copy)"


def size_arg(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size {text!r}; expected WIDTHxHEIGHT, e.g. 640x480") from None
    if w < 1 or h < 1:
        raise argparse.ArgumentTypeError(f"size {text!r}; both sides must be >= 1")
    return w, h


def _whole(text: str, lo: int, what: str = "") -> int:
    """``text`` as a whole number >= ``lo``, or an argparse error naming ``what``."""
    try:
        v = int(text)
    except ValueError:
        v = lo - 1
    if v < lo:
        raise argparse.ArgumentTypeError(f"{what}{text!r}; expected a whole number >= {lo}")
    return v


def _finite(text: str, positive: bool) -> float:
    """``text`` as a finite number > 0 (``positive``) or >= 0, or an argparse error."""
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and (v > 0 if positive else v >= 0)):
        raise argparse.ArgumentTypeError(f"{text!r}; expected a finite number {'> 0' if positive else '>= 0'}")
    return v


def seed_arg(text: str) -> int:
    return _whole(text, 0, "seed ")


def non_negative_int(text: str) -> int:
    return _whole(text, 0)


def positive_int(text: str) -> int:
    return _whole(text, 1)


def positive_float(text: str) -> float:
    return _finite(text, positive=True)


def non_negative_float(text: str) -> float:
    return _finite(text, positive=False)


def writable(path: Path) -> Path:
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


def out_dir(text: str) -> Path:
    path = writable(Path(text))
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: exists and is not a folder")
    return path


def out_file(*suffixes: str) -> Any:
    def parse(text: str) -> Path:
        path = Path(text)
        if path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(
                f"{text}: unknown file type {path.suffix!r}; allowed: {', '.join(suffixes)}"
            )
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text} is a folder; give a file name ending in {suffixes[0]}")
        return writable(path)

    return parse


MP4 = out_file(".mp4")
IMAGE = out_file(".png", ".jpg", ".jpeg")


def object_count(text: str) -> int:
    """Objects on one table: 1 to 10 (the scene's object slots)."""
    v = positive_int(text)
    if v > 10:
        raise argparse.ArgumentTypeError(f"{text!r}; a table holds 1 to 10 objects")
    return v


def object_args(p: argparse.ArgumentParser) -> None:
    from fetch_tidy.scene.object_sets import OBJECT_SETS

    p.add_argument("--object-set", default="auto", choices=OBJECT_SETS, help="object models (default auto)")
    p.add_argument("--ycb-dir", type=Path, default=None, help=YCB_DIR_HELP)


def style_arg(p: argparse.ArgumentParser) -> None:
    from fetch_tidy.scene.tidy import DEFAULT_STYLE, STYLES

    p.add_argument(
        "--style", default=DEFAULT_STYLE, choices=STYLES.names(), help=f"tidy style asked for (default {DEFAULT_STYLE})"
    )


def agent_args(p: argparse.ArgumentParser, agents: Sequence[str] | None = None) -> None:
    """A flag for every option the registered ``agents`` (default: all) declare
    (:class:`~fetch_tidy.agents.registry.AgentOption`); only the flags given reach
    :func:`agent_options`, so each agent's own defaults hold and a flag its agent does not take
    is a clear error."""
    from fetch_tidy.agents.registry import AGENTS

    group = p.add_argument_group("agent options (each agent takes those it declares)")
    names: list[str] = []
    for agent in agents or AGENTS.names():
        for option in AGENTS.get(agent).options:
            if option.name in names:
                continue
            names.append(option.name)
            flag = "--" + option.name.replace("_", "-")
            kwargs: dict[str, Any] = {
                "dest": option.name,
                "default": argparse.SUPPRESS,
                "help": f"{agent}: {option.help}",
            }
            if isinstance(option.default, bool):
                kwargs["action"] = argparse.BooleanOptionalAction
            elif isinstance(option.default, (int, float)):
                kwargs["type"] = type(option.default)
            else:
                kwargs["choices"] = option.allowed()
            group.add_argument(flag, **kwargs)
    p.set_defaults(agent_option_names=tuple(names))


def agent_options(args: argparse.Namespace) -> dict[str, Any]:
    """The agent options given on the command line (see :func:`agent_args`)."""
    return {name: getattr(args, name) for name in args.agent_option_names if hasattr(args, name)}


def env_args(p: argparse.ArgumentParser) -> None:
    object_args(p)
    p.add_argument("--seed", type=seed_arg, default=0, help="episode seed")
    p.add_argument("--n-objects", type=object_count, default=None, help="objects on the table, 1-10 (default 4-8)")


def count_kwargs(n_objects: int | None) -> dict[str, Any]:
    """Env settings that admit ``--n-objects K`` (the default range is 4-8)."""
    return {} if n_objects is None else {"min_objects": min(4, n_objects), "max_objects": max(8, n_objects)}


def object_range(text: str) -> tuple[int, int]:
    try:
        parts = [int(v) for v in text.split("-")]
    except ValueError:
        parts = []
    if len(parts) == 1:
        parts *= 2
    if len(parts) != 2 or not 1 <= parts[0] <= parts[1] <= 10:
        raise argparse.ArgumentTypeError(f"objects {text!r}; expected MIN-MAX with 1 <= MIN <= MAX <= 10, e.g. 4-8")
    return parts[0], parts[1]


def videos_arg(text: str) -> tuple[int, tuple[int, ...]]:
    try:
        if "," in text:  # episode indices; one index is written "I,"
            return 0, tuple(int(v) for v in text.split(",") if v)
        count = int(text)
    except ValueError:
        count = -1
    if count < 0:
        raise argparse.ArgumentTypeError(f"videos {text!r}; expected a count K >= 0 or episode indices I,J,...")
    return count, ()


def backend_args(p: argparse.ArgumentParser, unit: str) -> None:
    """``--backend``, ``--address`` and ``--workers``: where a job's ``unit``s (episodes, shards, chunks) run."""
    from fetch_tidy.parallel import BACKENDS

    p.add_argument(
        "--backend",
        default="local",
        choices=BACKENDS.names(),
        help=f"where {unit} run: local worker processes (default) or a Ray cluster (pip install 'fetch-tidy[ray]')",
    )
    p.add_argument(
        "--address",
        default=None,
        help="--backend ray: the cluster to join (HOST:PORT, ray://HOST:PORT or auto); default: the Ray instance "
        "started on this machine, else a new local one",
    )
    p.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        help="local: parallel worker processes (default 1); ray without --address: CPUs of the local Ray instance "
        "(default: all of this machine's)",
    )
