"""Files meant to outlive a run: written to a temporary name beside the target, then renamed into place.

A reader then sees either the whole old file or the whole new one, never a
truncated one, whatever kills the writer. State files read back on a rerun
(JSON) go through :func:`read_json`, which names the file and what to do when
it is damaged instead of raising a bare ``JSONDecodeError``.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from fetch_tidy.errors import ConfigError, StateFileError

_UMASK = os.umask(0o022)
os.umask(_UMASK)
#: Permissions of a file written here: what ``open()`` would give under the process's umask.
FILE_MODE = 0o666 & ~_UMASK


@contextlib.contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """A temporary path beside ``target`` to write to; renamed onto ``target`` when the block ends without error.

    The temporary name keeps ``target``'s suffix (writers that pick a format by
    extension, such as ffmpeg or OpenCV, still see it). On an error the
    temporary file is removed and ``target`` is left as it was.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.stem}.", suffix=f".part{target.suffix}")
    os.close(fd)
    tmp = Path(name)
    os.chmod(tmp, FILE_MODE)
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_failed(target: str | Path, what: str, cause: BaseException | str) -> OSError:
    """The error to raise when writing ``target`` failed inside a library that does not say why
    (torch's ``RuntimeError``, ffmpeg's silence): a disk-full ``OSError`` when the disk has no room
    left, else an I/O error naming ``what`` failed and its cause."""
    folder = Path(target).parent
    try:
        full = shutil.disk_usage(folder).free < 1 << 20
    except OSError:
        full = False
    code = errno.ENOSPC if full or "No space" in str(cause) else errno.EIO
    reason = "No space left on device" if code == errno.ENOSPC else f"{what} failed ({cause})"
    return OSError(code, reason, str(target))


def write_torch(target: str | Path, obj: Any) -> None:
    """``torch.save(obj)`` to ``target`` atomically; a failed write (a full disk, which torch reports
    as a ``RuntimeError``) is an ``OSError`` naming the file, and the old file stays."""
    import torch

    with atomic_path(target) as tmp:
        try:
            torch.save(obj, tmp)
        except RuntimeError as exc:
            raise write_failed(target, "writing the file", exc) from None


def write_bytes(target: str | Path, data: bytes) -> None:
    """Write ``data`` to ``target`` atomically."""
    with atomic_path(target) as tmp:
        tmp.write_bytes(data)


def write_text(target: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``target`` atomically."""
    write_bytes(target, text.encode())


def write_json(target: str | Path, data: Any, indent: int | None = 1) -> None:
    """Write ``data`` as JSON to ``target`` atomically."""
    write_text(target, json.dumps(data, indent=indent) + ("\n" if indent is not None else ""))


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file, hex (read in 1 MiB blocks): how files written here are verified later."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_json(path: str | Path, what_to_do: str = "delete it and rerun") -> Any:
    """The JSON in ``path``; a damaged file is a :class:`StateFileError` naming it and ``what_to_do``."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise StateFileError(f"{path} is damaged ({exc.__class__.__name__}: {exc}); {what_to_do}") from None


#: File types :func:`write_image` writes, by extension.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


def check_image_path(target: str | Path) -> Path:
    """``target`` as a Path, or a :class:`ConfigError` when its extension is not an image type written here."""
    path = Path(target)
    if path.suffix.lower() not in IMAGE_SUFFIXES:
        raise ConfigError(f"{path}: unknown image type {path.suffix!r}; allowed: {', '.join(IMAGE_SUFFIXES)}")
    return path


def write_image(target: str | Path, rgb: Any) -> Path:
    """Write an (H, W, 3) uint8 RGB image to ``target`` (PNG or JPEG, by extension) atomically."""
    import cv2

    path = check_image_path(target)
    with atomic_path(path) as tmp:
        if not cv2.imwrite(str(tmp), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
            raise ConfigError(f"could not encode an image for {path}")
    return path
