"""Bad inputs to the ``fetch-tidy`` command line: each must end in one line saying what is wrong
(exit 2 for a mistake in the arguments, 1 for a fault), never a traceback."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path
from typing import Any

from benchmarks.failure_paths import Case


def run_cli(argv: list[str]) -> tuple[int, str]:
    """``fetch-tidy ARGV`` in this process: (exit code, what it wrote to stderr)."""
    from fetch_tidy.cli import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's own errors
            code = int(exc.code) if isinstance(exc.code, int) else 2
    return code, err.getvalue()


def one_line_error(outcome: Any) -> bool:
    """A judge: the command exited 1 or 2 with an ``error:`` line last and no traceback."""
    if not isinstance(outcome, tuple):
        return False
    code, err = outcome
    lines = [line for line in err.strip().splitlines() if line.strip()]
    return code in (1, 2) and bool(lines) and "error:" in lines[-1] and "Traceback" not in err


def cases(work: Path, data: Path) -> list[Case]:
    """Every CLI case; ``work`` is a scratch folder, ``data`` a tiny dataset (48x32, 10 pairs)."""
    out = work / "cli"
    d = str(data)
    argvs: list[list[str]] = []
    for cmd in (["render"], ["tidy", "--no-video"], ["info"], ["imagine"]):
        argvs += [
            [*cmd, "--seed", "-1"],
            [*cmd, "--seed", "x"],
            [*cmd, "--n-objects", "0"],
            [*cmd, "--n-objects", "99"],
            [*cmd, "--object-set", "wood"],
            [*cmd, "--ycb-dir", str(work / "missing")],
        ]
    argvs += [
        ["render", "--out", str(out / "a.avi")],
        ["render", "--out", "/proc/nope/a.mp4"],
        ["render", "--steps", "0"],
        ["render", "--steps", "x"],
        ["render", "--camera", "nowhere", "--object-set", "proxy", "--steps", "1"],
        ["render", "--size", "0x0"],
        ["render", "--size", "10"],
        ["render", "--size", "99999x99999"],
        ["tidy", "--agent", "psychic"],
        ["tidy", "--grasp", "glue"],
        ["tidy", "--agent", "oracle", "--imaginer", "rule", "--no-video"],
        ["tidy", "--imaginer", "psychic"],
        ["tidy", "--style", "zigzag"],
        ["tidy", "--out", str(out / "t.gif")],
        ["imagine", "--style", "zigzag", "--object-set", "proxy"],
        ["imagine", "--imaginer", "psychic"],
        ["imagine", "--weights", str(work / "missing"), "--object-set", "proxy"],
        ["imagine", "--out", str(out / "i.bmp")],
        ["demo", "--seed", "-3"],
        ["demo", "--n-objects", "0"],
        ["demo", "--imaginer", "psychic"],
        ["demo", "--out", str(out / "d.txt")],
        ["demo", "--object-set", "proxy"],
    ]
    argvs += _benchmark(out) + _data(out, d) + _train(out, d) + _evaluate(out, d) + _assets(work, out)
    return [Case("cli", " ".join(a), lambda a=a: run_cli(a), one_line_error) for a in argvs]


def _benchmark(out: Path) -> list[list[str]]:
    b = ["benchmark", "--out", str(out / "b")]
    return [
        [*b, "--episodes", "0"],
        [*b, "--episodes", "x"],
        [*b, "--seed", "-1"],
        [*b, "--suite", "secret"],
        [*b, "--suite", "dev", "--seed", "3"],
        [*b, "--suite", "dev", "--episodes", "5000"],
        [*b, "--objects", "9-3"],
        [*b, "--objects", "x"],
        [*b, "--objects", "0-11"],
        [*b, "--workers", "0"],
        [*b, "--workers", "x"],
        [*b, "--agent", "psychic"],
        [*b, "--agent", "oracle", "--imaginer", "rule"],
        [*b, "--agent", "oracle", "--no-depth"],
        [*b, "--agent", "imagined", "--imaginer", "psychic"],
        [*b, "--agent", "imagined", "--estimator", "psychic"],
        [*b, "--agent", "imagined", "--initial-poses", "dream"],
        [*b, "--grasp", "glue"],
        [*b, "--planner", "teleport"],
        [*b, "--object-names", "bogus"],
        [*b, "--object-names", ","],
        [*b, "--videos", "x"],
        [*b, "--videos", "-1"],
        [*b, "--episodes", "2", "--videos", "5,"],
        [*b, "--backend", "cloud"],
        [*b, "--backend", "local", "--address", "10.0.0.1:6379"],
        [*b, "--style", "zigzag"],
        ["benchmark", "--out", "/proc/nope"],
        [*b, "--object-set", "ycb", "--ycb-dir", str(out / "missing")],
    ]


def _data(out: Path, d: str) -> list[list[str]]:
    g = ["data", "generate", "--out", str(out / "g")]
    return [
        [*g, "--pairs", "0"],
        [*g, "--pairs", "x"],
        ["data", "generate", "--pairs", "5"],
        [*g, "--pairs", "2", "--views", "nowhere"],
        [*g, "--pairs", "2", "--views", ""],
        [*g, "--pairs", "2", "--size", "0x0"],
        [*g, "--pairs", "2", "--objects", "5-2"],
        [*g, "--pairs", "2", "--style", "zigzag"],
        [*g, "--pairs", "2", "--role", "secret"],
        [*g, "--pairs", "2", "--multisets", "some"],
        [*g, "--pairs", "2", "--gap", "nan"],
        [*g, "--pairs", "2", "--gap", "-1"],
        [*g, "--pairs", "2", "--shard-size", "0"],
        [*g, "--pairs", "2", "--workers", "0"],
        ["data", "generate", "--out", "/proc/nope", "--pairs", "2"],
        ["data", "generate", "--out", d, "--pairs", "3", "--object-set", "proxy"],
        ["data", "show", str(out / "missing")],
        ["data", "show", d, "--out", str(out / "s.gif")],
        ["data", "show", d, "--pairs", "0"],
        ["data", "show", d, "--view", "nowhere"],
    ]


def _train(out: Path, d: str) -> list[list[str]]:
    t = ["train", "segment", "--data", d, "--out", str(out / "tr")]
    return [
        ["train", "teleport", "--data", d, "--out", str(out / "tr")],
        ["train", "segment", "--data", str(out / "missing"), "--out", str(out / "tr")],
        [*t, "--steps", "0"],
        [*t, "--batch", "0"],
        [*t, "--batch", "1000", "--steps", "1"],
        [*t, "--lr", "-1"],
        [*t, "--lr", "nan"],
        [*t, "--view", "nowhere", "--steps", "1"],
        [*t, "--seed", "-1"],
        [*t, "--checkpoint-every", "0"],
        [*t, "--no-latent", "--steps", "1"],
        [*t, "--fresh-placer", "--steps", "1"],
        [*t, "--separation-weight", "-1"],
        [*t, "--resume-from", str(Path(d) / "manifest.json"), "--steps", "1"],
        [*t, "--resume-from", str(out / "missing.pt"), "--steps", "1"],
        ["export", str(out / "missing"), "--out", str(out / "w.pt")],
        ["export", d, "--out", str(out / "w.txt")],
        ["export", d, "--out", str(out / "w.pt")],
    ]


def _evaluate(out: Path, d: str) -> list[list[str]]:
    e = ["evaluate", "imagine", "--data", d, "--out", str(out / "e"), "--latency-images", "0"]
    return [
        [*e, "--imaginers", "ours,magic"],
        [*e, "--imaginers", ""],
        [*e, "--counter", "abacus"],
        [*e, "--limit", "0"],
        [*e, "--view", "nowhere", "--imaginers", "rule"],
        [*e[:-2], "--latency-images", "-1"],
        [*e, "--weights", str(out / "missing"), "--imaginers", "ours"],
        [*e, "--final", "--imaginers", "rule"],
        ["evaluate", "imagine", "--data", str(out / "missing"), "--out", str(out / "e")],
        [*e, "--gpus-per-task", "-1"],
        [*e, "--backend", "cloud"],
        ["evaluate", "something", "--data", d, "--out", str(out / "e")],
    ]


def _assets(work: Path, out: Path) -> list[list[str]]:
    can = ["assets", "ycb", "--objects", "005_tomato_soup_can", "--out", str(out / "y")]
    return [
        ["assets", "ycb", "--objects", "bogus", "--out", str(out / "y")],
        [*can, "--base-url", (work / "m").as_uri()],
        [*can, "--base-url", "ftp://example.invalid"],
        ["assets", "compact", "--from", str(work / "missing"), "--out", str(out / "c")],
        ["assets", "compact", "--from", str(work), "--out", str(out / "c"), "--texture-size", "0"],
        ["assets", "teleport"],
    ]
