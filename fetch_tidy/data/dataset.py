"""A PyTorch ``Dataset`` over a paired messy/tidy dataset folder, with splits by scene.

A ``train`` set serves its ``train`` and ``val`` splits (and ``all``); a frozen ``test`` set
(:mod:`fetch_tidy.data.protocol`) is refused here: only the final evaluation's reader,
:class:`fetch_tidy.imagine.evaluation.test_set.FrozenTestSet`, opens one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from fetch_tidy import checks
from fetch_tidy.data.protocol import split_of
from fetch_tidy.data.shards import read_manifest, read_shard
from fetch_tidy.errors import ConfigError, StateFileError
from fetch_tidy.scene.tidy import DEFAULT_STYLE

#: Splits of a ``train`` set.
SPLITS = ("train", "val", "all")


def role_of(manifest: dict[str, Any]) -> str:
    """A dataset's role (:data:`fetch_tidy.data.protocol.ROLES`) from its manifest."""
    return str(manifest["generation"].get("role", "train"))


class PairDataset(Dataset):
    """Pairs of one split; item ``k`` is a dict of tensors for one pair and view.

    Keys: ``messy_rgb`` / ``tidy_rgb`` (3, H, W) float in [0, 1]; ``messy_semantic`` /
    ``tidy_semantic`` and ``messy_instance`` / ``tidy_instance`` (H, W) int64; ``messy_depth`` /
    ``tidy_depth`` (1, H, W) float metres; ``view`` (int, index into the manifest's views),
    ``pair_index`` (int).

    Args:
        root: dataset folder.
        split: ``train``, ``val`` or ``all``.
        views: view names to serve (default: all of the dataset's).

    Raises:
        ConfigError: ``root`` is a frozen test set, or ``split`` is ``test`` (a test set is a
            dataset of its own, made with ``--role test``).
    """

    #: Whether this reader opens frozen test sets (only the final evaluation's reader does).
    reads_test_sets = False

    def __init__(self, root: str | Path, split: str = "train", views: tuple[str, ...] | None = None) -> None:
        if split == "test" and not self.reads_test_sets:
            raise ConfigError(
                "split 'test': a dataset's test scenes are a set of their own (fetch-tidy data generate --role "
                "test), read only by `fetch-tidy evaluate imagine --final`; choose train, val or all"
            )
        self.root = Path(root)
        self.manifest = read_manifest(self.root)
        self.role = role_of(self.manifest)
        if self.role == "test" and not self.reads_test_sets:
            raise ConfigError(
                f"{root} is a frozen test set: training and model selection never read it; measure on the val "
                "split of a train set, and on this set only with `fetch-tidy evaluate imagine --final`"
            )
        if self.role == "test":
            split = "all"
        checks.choice("split", split, SPLITS)
        gen = self.manifest["generation"]
        if not self.manifest.get("complete"):
            raise ConfigError(f"{root} is incomplete; rerun the same `fetch-tidy data generate` command to finish it")
        all_views = list(gen["views"])
        chosen = list(views) if views is not None else all_views
        unknown = [v for v in chosen if v not in all_views]
        if unknown:
            raise ConfigError(f"views {unknown} are not in this dataset; it has {', '.join(all_views)}")
        self.views = [all_views.index(v) for v in chosen]
        self.shard_size = int(gen["shard_size"])
        #: Indices of the split's pairs, ascending.
        self.pairs = [i for i in range(int(gen["pairs"])) if split == "all" or split_of(i) == split]
        self.items = [(i, v) for i in self.pairs for v in self.views]
        #: The SHA-256 the manifest records of each shard: every shard read is checked against it.
        self.shard_sha256: dict[str, str] = dict(self.manifest.get("shard_sha256", {}))
        self._cache: tuple[int, dict[str, np.ndarray]] | None = None
        self._memory: dict[str, np.ndarray] | None = None
        self._row: dict[int, int] = {}

    @property
    def tidy_style(self) -> str:
        """The tidy style the dataset's tidy scenes follow (``rows`` for datasets that predate styles)."""
        return str(self.manifest["env"].get("tidy_style", DEFAULT_STYLE))

    def preload(self, keys: tuple[str, ...] = ("rgb", "semantic", "instance", "depth")) -> PairDataset:
        """Read the split's arrays of ``keys`` into memory once (training draws random pairs, and
        decompressing a shard per item would dominate a step). Returns ``self``."""
        pairs = self.pairs
        chunks: dict[str, list[np.ndarray]] = {k: [] for k in keys}
        for shard in sorted({i // self.shard_size for i in pairs}):
            data = self._read(shard)
            rows = [i % self.shard_size for i in pairs if i // self.shard_size == shard]
            for k in keys:
                chunks[k].append(data[k][rows])
        self._memory = {k: np.concatenate(v) for k, v in chunks.items()}
        self._row = {i: r for r, i in enumerate(pairs)}
        return self

    def __len__(self) -> int:
        return len(self.items)

    def _shard(self, index: int) -> dict[str, np.ndarray]:
        if self._cache is None or self._cache[0] != index:
            self._cache = (index, self._read(index))
        return self._cache[1]

    def _read(self, index: int) -> dict[str, np.ndarray]:
        """Shard ``index``, checked against the manifest's record of it (a complete dataset records every shard)."""
        recorded = self.shard_sha256.get(str(index))
        if recorded is None:
            raise StateFileError(
                f"{self.root}'s manifest records no SHA-256 of shard {index}; rerun the same "
                "`fetch-tidy data generate` command to finish the dataset"
            )
        data = read_shard(self.root, index, recorded)
        rows = min(self.shard_size, int(self.manifest["generation"]["pairs"]) - index * self.shard_size)
        if len(data["rgb"]) != rows:
            raise StateFileError(f"shard {index} of {self.root} holds {len(data['rgb'])} pairs; it should hold {rows}")
        return data

    def pair(self, index: int) -> dict[str, np.ndarray]:
        """Every array of pair ``index`` (all views), as stored."""
        shard = self._shard(index // self.shard_size)
        k = index % self.shard_size
        return {key: (arr if key == "intrinsics" else arr[k]) for key, arr in shard.items()}

    def __getitem__(self, k: int) -> dict[str, Any]:
        index, view = self.items[k]
        if self._memory is not None:
            p = {key: arr[self._row[index]] for key, arr in self._memory.items()}
        else:
            p = self.pair(index)
        out: dict[str, Any] = {"view": view, "pair_index": index}
        for s, scene in enumerate(("messy", "tidy")):
            if "rgb" in p:
                out[f"{scene}_rgb"] = torch.from_numpy(p["rgb"][s, view]).permute(2, 0, 1).float() / 255.0
            for key in ("semantic", "instance"):
                if key in p:
                    out[f"{scene}_{key}"] = torch.from_numpy(p[key][s, view].astype(np.int64))
            if "depth" in p:
                out[f"{scene}_depth"] = torch.from_numpy(p["depth"][s, view].astype(np.float32))[None]
        return out
