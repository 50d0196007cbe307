"""Reading checkpoint and weights files as data: tensors, numbers, strings and containers only."""

from __future__ import annotations

import pickle
import re
from pathlib import Path
from typing import Any

import torch

from fetch_tidy.errors import WeightsError

#: File name of a training run's checkpoint.
CHECKPOINT = "checkpoint.pt"


def read_checkpoint(path: Path) -> dict[str, Any]:
    """Load a checkpoint or weights file as data only: tensors, numbers, strings and containers.

    A file that holds anything else (a pickled object runs code when unpickled) is refused
    without running it, as are damaged files and tensors holding NaN or infinity.

    Raises:
        WeightsError: the file is damaged, unsafe, not a fetch-tidy file, or holds NaN or inf.
    """
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        found = re.search(r"GLOBAL (\S+)", str(exc))
        if found is None:
            raise WeightsError(
                f"{path} cannot be read as a torch file (damaged, or no weights or checkpoint file at all); give a "
                "file written by fetch-tidy train or export, or fetch a damaged one again"
            ) from None
        raise WeightsError(
            f"{path} holds Python objects other than tensors and plain data ({found.group(1)}), which fetch-tidy "
            "never loads (they could run code); use a file written by fetch-tidy train or export"
        ) from None
    except Exception as exc:  # torch raises many kinds on a damaged file
        raise WeightsError(
            f"{path} cannot be read as a torch file ({type(exc).__name__}: damaged, or no weights or checkpoint "
            "file at all); give a file written by fetch-tidy train or export, or fetch a damaged one again"
        ) from None
    if not isinstance(state, dict):
        raise WeightsError(f"{path} is not a fetch-tidy checkpoint")
    bad = _non_finite(state)
    if bad:
        raise WeightsError(f"{path} holds NaN or infinite values in {', '.join(bad[:5])}; it cannot be used")
    return state


def _non_finite(tree: Any, prefix: str = "") -> list[str]:
    """Keys (dotted) of the floating-point tensors in ``tree`` that hold NaN or infinity."""
    if isinstance(tree, torch.Tensor):
        return [prefix or "<tensor>"] if tree.is_floating_point() and not bool(torch.isfinite(tree).all()) else []
    if isinstance(tree, dict):
        return [k for key, v in tree.items() for k in _non_finite(v, f"{prefix}.{key}" if prefix else str(key))]
    if isinstance(tree, (list, tuple)):
        return [k for i, v in enumerate(tree) for k in _non_finite(v, f"{prefix}[{i}]")]
    return []
