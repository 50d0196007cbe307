"""The ``fetch-tidy`` command line: run and film episodes, benchmark agents, make data, train and
evaluate goal imagination, fetch assets. One module per command group (``episodes``, ``assets``,
``data``, ``imagination``), their shared argument types in ``args``.

The command line is the top of the stack: unlike the library modules of
``fetch_tidy``, it may use ``fetch_tidy.envs`` and ``fetch_tidy.agents``.
"""

from __future__ import annotations

import argparse
import errno
import logging
import sys

from fetch_tidy.errors import FetchTidyError


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``fetch-tidy``."""
    from fetch_tidy.cli import assets, data, episodes, imagination

    parser = argparse.ArgumentParser(
        prog="fetch-tidy",
        description="A Fetch robot that tidies a table by itself: run and film episodes, benchmark agents, "
        "make the paired dataset, train and evaluate goal imagination, fetch assets.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    sub = parser.add_subparsers(dest="command", required=True)
    for group in (episodes, assets, data, imagination):
        group.add_parsers(sub)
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
