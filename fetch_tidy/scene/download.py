"""Download the official YCB google_16k meshes into a folder laid out as the official release."""

from __future__ import annotations

import os
import shutil
import tarfile
import tempfile
import urllib.request
from collections.abc import Sequence
from pathlib import Path

from tqdm import tqdm

from fetch_tidy.errors import DownloadError
from fetch_tidy.scene.catalog import validate_names

#: Where the YCB project publishes its google_16k archives, ``{base}/{name}_google_16k.tgz``.
YCB_BASE_URL = "http://ycb-benchmarks.s3-website-us-east-1.amazonaws.com/data/google"


def download_ycb(
    out: Path, names: Sequence[str], base_url: str = YCB_BASE_URL, force: bool = False, timeout: float = 60.0
) -> list[Path]:
    """Fetch and unpack ``{name}/google_16k/`` for each name into ``out``; objects already there are kept.

    ``base_url`` may be a ``file://`` URL of a local mirror. Each archive is
    unpacked into a temporary folder and moved into place whole, so an
    interrupted download leaves no half object behind and a rerun resumes.

    Returns:
        The object folders now present.
    """
    names = validate_names(tuple(names))
    out = Path(out).expanduser()
    out.mkdir(parents=True, exist_ok=True)
    done = []
    for name in tqdm(names, desc="YCB objects", unit="obj"):
        target = out / name / "google_16k"
        if (target / "textured.obj").is_file() and not force:
            done.append(out / name)
            continue
        url = f"{base_url.rstrip('/')}/{name}_google_16k.tgz"
        with tempfile.TemporaryDirectory(dir=out, prefix=".download-") as tmp:
            archive = Path(tmp) / "a.tgz"
            try:
                with urllib.request.urlopen(url, timeout=timeout) as resp, archive.open("wb") as fh:
                    shutil.copyfileobj(resp, fh)
                with tarfile.open(archive) as tar:
                    _safe_extract(tar, Path(tmp) / "x")
            except (OSError, tarfile.TarError) as exc:
                raise DownloadError(f"could not fetch {url}: {exc}") from None
            got = Path(tmp) / "x" / name / "google_16k"
            if not (got / "textured.obj").is_file():
                raise DownloadError(f"{url} does not hold {name}/google_16k/textured.obj")
            if target.exists():
                shutil.rmtree(target)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(got, target)
        done.append(out / name)
    return done


def _safe_extract(tar: tarfile.TarFile, dest: Path) -> None:
    """Extract regular files and folders only, none outside ``dest`` (tarfile's "data" filter where it exists)."""
    if hasattr(tarfile, "data_filter"):
        tar.extractall(dest, filter="data")
        return
    root = dest.resolve()
    for member in tar.getmembers():
        target = (dest / member.name).resolve()
        if not (member.isfile() or member.isdir()) or not target.is_relative_to(root):
            raise DownloadError(f"refusing archive member {member.name!r}")
    tar.extractall(dest)  # noqa: S202 - members checked above
