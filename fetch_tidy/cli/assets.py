"""``fetch-tidy assets ycb | compact``: the YCB objects, downloaded or made compact."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from fetch_tidy.cli.args import (
    positive_int,
)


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


def add_parsers(sub: Any) -> None:
    """The asset commands."""
    p = sub.add_parser("assets", help="download assets")
    asub = p.add_subparsers(dest="asset", required=True)
    y = asub.add_parser("ycb", help="download the official YCB google_16k meshes of the ten objects")
    y.add_argument("--out", type=Path, default=None, help="folder (default: the fetch-tidy cache, found automatically)")
    y.add_argument("--objects", default=None, help="comma-separated object names (default: all ten)")
    y.add_argument(
        "--base-url",
        default=None,
        help="mirror of the YCB archives (https://, http:// or file://; default: the YCB bucket over https)",
    )
    y.add_argument("--force", action="store_true", help="download again even if present")
    y.set_defaults(func=_cmd_assets)
    c = asub.add_parser("compact", help="make the compact copy of the ten YCB objects shipped in the package")
    c.add_argument("--from", dest="source", type=Path, required=True, help="a full YCB folder (either layout)")
    c.add_argument("--out", type=Path, default=None, help="folder to write (default: the package's assets/ycb)")
    c.add_argument("--texture-size", type=positive_int, default=None, help="longest texture side, px (default 512)")
    c.set_defaults(func=_cmd_assets_compact)
