"""Download the official YCB google_16k meshes into a folder laid out as the official release.

Nothing half-done is ever left where it reads as a YCB object: each archive is
fetched and unpacked in a temporary folder beside ``out`` (never inside it),
checked (``textured.obj`` that MuJoCo reads, ``texture_map.png`` that decodes,
and the archive's size and SHA-256 against :data:`KNOWN_ARCHIVES` where the
package knows them), and only then renamed into place. Temporary folders of a
killed run are removed by the next one. Each object's archive size and SHA-256
are recorded in ``out/downloads.json``; a later download of an object recorded
there must give the same bytes (a changed or tampered archive is refused, and
deleting the record is how to accept a new one). Archives are fetched over HTTPS
by default and are at most :data:`MAX_ARCHIVE_BYTES`.
"""

from __future__ import annotations

import os
import shutil
import tarfile
import tempfile
import urllib.request
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
from tqdm import tqdm

from fetch_tidy.atomic import file_sha256, read_json, write_json
from fetch_tidy.errors import DownloadError, ObjectSetError
from fetch_tidy.scene.catalog import validate_names
from fetch_tidy.scene.meshes import load_mesh_arrays

#: Where the YCB project publishes its google_16k archives, ``{base}/{name}_google_16k.tgz`` (its
#: S3 bucket over HTTPS; the project's web pages link the same files over plain HTTP).
YCB_BASE_URL = "https://ycb-benchmarks.s3.amazonaws.com/data/google"
#: Largest archive accepted (the google_16k archives are some 10-60 MB): a larger answer is not one.
MAX_ARCHIVE_BYTES = 300 * 1024 * 1024
#: Archive (size in bytes, SHA-256) by object name, for archives whose published bytes the package
#: knows; a downloaded archive that differs is refused. Archives not listed are checked by content.
KNOWN_ARCHIVES: dict[str, tuple[int, str]] = {}
RECORD = "downloads.json"
_TMP_PREFIX = ".ycb-download-"


def download_ycb(
    out: Path,
    names: Sequence[str],
    base_url: str = YCB_BASE_URL,
    force: bool = False,
    timeout: float = 60.0,
    known: dict[str, tuple[int, str]] | None = None,
) -> list[Path]:
    """Fetch, check and unpack ``{name}/google_16k/`` for each name into ``out``; objects already there are kept.

    ``base_url`` may be a ``file://`` URL of a local mirror. An interrupted
    download leaves no half object behind, and a rerun resumes.

    Args:
        known: archive (size, SHA-256) by name to check against; default :data:`KNOWN_ARCHIVES`.

    Returns:
        The object folders now present.

    Raises:
        DownloadError: an archive cannot be fetched, is damaged, differs from its known size or hash,
            or lacks a file an object needs.
    """
    names = validate_names(tuple(names))
    known = KNOWN_ARCHIVES if known is None else known
    out = Path(out).expanduser()
    out.parent.mkdir(parents=True, exist_ok=True)
    for stale in out.parent.glob(f"{_TMP_PREFIX}{out.name}-*"):
        shutil.rmtree(stale, ignore_errors=True)  # left by a killed run
    done = []
    for name in tqdm(names, desc="YCB objects", unit="obj"):
        target = out / name / "google_16k"
        if _complete(target) and not force:
            done.append(out / name)
            continue
        url = f"{base_url.rstrip('/')}/{name}_google_16k.tgz"
        record = _record(out)
        expected = known.get(name) or _recorded(record, name)
        size, digest = _fetch(url, name, out, expected, timeout)
        record[name] = {"url": url, "bytes": size, "sha256": digest}
        write_json(out / RECORD, record)
        done.append(out / name)
    return done


def _record(out: Path) -> dict[str, Any]:
    """The download record of ``out`` (what earlier verified downloads gave)."""
    record = read_json(out / RECORD, "delete it; it is rebuilt") if (out / RECORD).is_file() else {}
    if not isinstance(record, dict):
        raise DownloadError(f"{out / RECORD} is not a download record; delete it and rerun")
    return record


def _recorded(record: dict[str, Any], name: str) -> tuple[int, str] | None:
    """(bytes, SHA-256) an earlier download of ``name`` gave, if recorded."""
    entry = record.get(name)
    if (
        not isinstance(entry, dict)
        or not isinstance(entry.get("bytes"), int)
        or not isinstance(entry.get("sha256"), str)
    ):
        return None
    return entry["bytes"], entry["sha256"]


def _download(url: str, archive: Path, timeout: float) -> None:
    """Copy ``url`` to ``archive``, refusing an answer larger than :data:`MAX_ARCHIVE_BYTES`."""
    try:
        with urllib.request.urlopen(url, timeout=timeout) as resp, archive.open("wb") as fh:
            length = resp.headers.get("Content-Length") if hasattr(resp, "headers") else None
            if length is not None and length.isdigit() and int(length) > MAX_ARCHIVE_BYTES:
                raise DownloadError(f"{url} is {int(length)} bytes; an archive is at most {MAX_ARCHIVE_BYTES}")
            copied = 0
            for block in iter(lambda: resp.read(1 << 20), b""):
                copied += len(block)
                if copied > MAX_ARCHIVE_BYTES:
                    raise DownloadError(f"{url} sent more than {MAX_ARCHIVE_BYTES} bytes; not an object archive")
                fh.write(block)
    except OSError as exc:
        raise DownloadError(f"could not fetch {url}: {exc}") from None


def _fetch(url: str, name: str, out: Path, known: tuple[int, str] | None, timeout: float) -> tuple[int, str]:
    """Fetch, check and unpack one object's archive into ``out``; (archive bytes, SHA-256)."""
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=f"{_TMP_PREFIX}{out.name}-") as tmp:
        archive = Path(tmp) / "a.tgz"
        _download(url, archive, timeout)
        size, digest = archive.stat().st_size, file_sha256(archive)
        if known is not None and known != (size, digest):
            raise DownloadError(
                f"{url} is {size} bytes with SHA-256 {digest[:12]}..., expected {known[0]} bytes "
                f"and {known[1][:12]}... (the package's record, or {RECORD} of an earlier download): damaged "
                f"or changed; nothing was kept (delete its entry in {RECORD} to accept a new archive)"
            )
        try:
            with tarfile.open(archive) as tar:
                _safe_extract(tar, Path(tmp) / "x")
        except (OSError, EOFError, zlib.error, tarfile.TarError) as exc:
            raise DownloadError(f"{url} is not a complete .tgz archive ({exc}); nothing was kept") from None
        got = Path(tmp) / "x" / name / "google_16k"
        _check_object(got, url, name)
        target = out / name / "google_16k"
        if target.exists():
            shutil.rmtree(target)
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(got, target)
    return size, digest


#: Files of an official YCB object folder (``NAME/google_16k/``) that fetch-tidy reads.
NEEDED = ("textured.obj", "texture_map.png")


def _complete(folder: Path) -> bool:
    return all((folder / f).is_file() for f in NEEDED)


def _check_object(folder: Path, url: str, name: str) -> None:
    """Refuse an unpacked object whose mesh MuJoCo cannot read or whose texture does not decode."""
    for needed in NEEDED:
        if not (folder / needed).is_file():
            raise DownloadError(f"{url} does not hold {name}/google_16k/{needed}; nothing was kept")
    try:
        load_mesh_arrays(folder / "textured.obj")
    except ObjectSetError as exc:
        raise DownloadError(f"{url}: {exc}; nothing was kept") from None
    if cv2.imread(str(folder / "texture_map.png"), cv2.IMREAD_COLOR) is None:
        raise DownloadError(f"{url}: texture_map.png is not a readable image; nothing was kept")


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
