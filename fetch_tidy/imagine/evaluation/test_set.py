"""The one reader of frozen test sets, and the log of every reading.

A test set (``fetch-tidy data generate --role test``) measures a model once it is chosen; it
never chooses anything. :class:`~fetch_tidy.data.dataset.PairDataset` (what training and model
selection read) refuses it; :class:`FrozenTestSet`, used only by the final evaluation
(``fetch-tidy evaluate imagine --final``), opens it. Each final evaluation is logged
(:func:`log_reading`): date, commit, the digests of the weights files and of the test sets, the
commands that make the sets again, and the numbers. The same weights are measured on the same
test sets once: a second reading is refused while the log holds the first (delete its entry, in
the open, to measure again).
"""

from __future__ import annotations

import datetime
import hashlib
import re
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from fetch_tidy.atomic import file_sha256, write_text
from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.data.shards import read_manifest
from fetch_tidy.errors import ConfigError


class FrozenTestSet(PairDataset):
    """Every pair of a frozen test set (and nothing else: a train set is refused)."""

    reads_test_sets = True

    def __init__(self, root: str | Path, views: tuple[str, ...] | None = None) -> None:
        if read_manifest(Path(root))["generation"].get("role", "train") != "test":
            raise ConfigError(
                f"{root} is a train set; the final evaluation reads only frozen test sets "
                "(fetch-tidy data generate --role test); measure a train set's val split without --final"
            )
        super().__init__(root, "test", views)


def set_digest(root: str | Path) -> str:
    """SHA-256 over a test set's generation settings and shard digests (what it holds)."""
    m = read_manifest(Path(root))
    text = repr((sorted(m["generation"].items()), sorted(m["shard_sha256"].items())))
    return hashlib.sha256(text.encode()).hexdigest()


def weights_digests(folder: str | Path) -> dict[str, str]:
    """SHA-256 of every weights file (``*.pt``) in ``folder``, by file name."""
    return {p.name: file_sha256(p) for p in sorted(Path(folder).glob("*.pt"))}


def reading_key(weights: Mapping[str, str], sets: Sequence[str], imaginers: Sequence[str]) -> str:
    """What one final evaluation measured: these weights, on these test sets, with these imaginers."""
    text = repr((sorted(weights.items()), sorted(sets), sorted(imaginers)))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def check_unread(log: str | Path, key: str) -> None:
    """Refuse a final evaluation the log already holds."""
    path = Path(log)
    if path.exists() and re.search(rf"^- key: `{key}`$", path.read_text(), re.M):
        raise ConfigError(
            f"{path} already holds a final evaluation of these weights on these test sets (key {key}); a test set "
            "measures a model once. Measure a new model, or delete that entry, in the open, to measure again"
        )


def source_commit() -> str:
    """The checkout's commit, marked when tracked files differ from it: read it when a reading
    starts, before the reading writes its own results into the tree."""
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    if out.returncode != 0:
        return "unknown"
    return out.stdout.strip() + (" (with uncommitted changes)" if dirty.stdout.strip() else "")


def log_reading(
    log: str | Path,
    key: str,
    command: str,
    weights: Mapping[str, str],
    sets: Mapping[str, str],
    table: str,
    versions: Mapping[str, Any],
    made: Sequence[str] = (),
    *,
    commit: str,
) -> Path:
    """Append one final evaluation to ``log`` (rewritten atomically); return its path. ``made``: the
    commands that make the test sets again (:func:`~fetch_tidy.data.generate.remake_command`), so a
    lost set can be rebuilt and checked against its digest. ``commit``: the code measured
    (:func:`source_commit` when the reading started)."""
    path = Path(log)
    old = (
        path.read_text()
        if path.exists()
        else (
            "# Final evaluations of goal imagination on frozen test sets\n\n"
            "One entry per reading, appended by `fetch-tidy evaluate imagine --final`; a test set measures a "
            "model once (the key is what was measured: the weights, the test sets, the imaginers).\n"
        )
    )
    when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        f"\n## {when}, commit {commit}\n",
        f"- key: `{key}`",
        f"- command: `{command}`",
        "- weights: " + ", ".join(f"{n} `{d[:12]}`" for n, d in weights.items()),
        "- test sets: " + ", ".join(f"{r} `{d[:12]}`" for r, d in sets.items()),
        *(["- made with (rerun one to rebuild a lost set; its digest above checks it):"] if made else []),
        *(f"  - `{c}`" for c in made),
        "- versions: " + ", ".join(f"{k} {v}" for k, v in versions.items() if k in ("mujoco", "torch", "ompl", "mink")),
        "",
        table.strip(),
        "",
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, old + "\n".join(lines))
    return path
