"""Weights files of the inference networks: load with checks (:mod:`fetch_tidy.imagine.training.export` writes them).

A weights file (``*.pt``) holds the network's kind and settings, its state in float16, and
where it came from (stage, training settings, data, steps, wall time). The shipped ones live in
``fetch_tidy/imagine/weights/`` beside a model card (``*.md``) each.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torch import nn

from fetch_tidy.errors import ConfigError, WeightsError
from fetch_tidy.imagine.checkpoints import read_checkpoint
from fetch_tidy.imagine.networks.models import build_model
from fetch_tidy.scene.catalog import OBJECT_NAMES

FORMAT = "fetch-tidy-weights"
#: The style inputs of files written before weights named them (their networks learned these three).
LEGACY_STYLE_NAMES = ("rows", "columns", "size")
#: Kinds of network that take a tidy style as input.
STYLED_KINDS = ("arranger", "translator")
#: Folder of the shipped weights.
SHIPPED = Path(__file__).resolve().parent / "weights"


def load_weights(
    path: str | Path, kind: str | None = None, device: str | torch.device = "cpu"
) -> tuple[nn.Module, dict[str, Any]]:
    """Load a weights file: (network in eval mode on ``device``, its metadata).

    Raises :class:`ConfigError` if the file is missing, damaged, of another kind or does not fit
    the network it describes.
    """
    path = Path(path)
    if not path.exists():
        raise ConfigError(
            f"weights file {path} does not exist; train the stage (fetch-tidy train) or reinstall fetch-tidy"
        )
    payload = read_checkpoint(path)
    if payload.get("format") != FORMAT:
        raise ConfigError(f"{path} is not a fetch-tidy weights file (a training checkpoint? export it first)")
    _check_payload(path, payload)
    if kind is not None and payload["kind"] != kind:
        raise ConfigError(f"{path} holds a {payload['kind']} network; a {kind} is needed here")
    classes = payload.get("classes")
    if classes is not None and list(classes) != list(OBJECT_NAMES):
        raise WeightsError(
            f"{path} was trained on the object classes {list(classes)}; this catalogue has {list(OBJECT_NAMES)}"
        )
    kwargs = dict(payload["kwargs"])
    if payload["kind"] in STYLED_KINDS and kwargs.get("styled", True):
        kwargs.setdefault("style_names", list(LEGACY_STYLE_NAMES))
    net = build_model(payload["kind"], kwargs)
    try:
        net.load_state_dict({k: v.float() if v.dtype == torch.float16 else v for k, v in payload["state_dict"].items()})
    except RuntimeError as exc:
        raise ConfigError(f"{path} does not fit its {payload['kind']} network: {str(exc).splitlines()[0]}") from None
    net.eval().to(device)
    meta = {k: v for k, v in payload.items() if k != "state_dict"}
    return net, meta


def _check_payload(path: Path, payload: dict[str, Any]) -> None:
    """The fields a weights file must hold, of their types (a :class:`WeightsError` naming the first that is not)."""
    kinds = {"kind": str, "kwargs": dict, "state_dict": dict}
    for key, cls in kinds.items():
        if not isinstance(payload.get(key), cls):
            raise WeightsError(f"{path} has no {key} ({cls.__name__}); it is not a whole fetch-tidy weights file")
    bad = [k for k, v in payload["state_dict"].items() if not isinstance(v, torch.Tensor)]
    if bad:
        raise WeightsError(
            f"{path}: its state_dict holds non-tensors ({', '.join(map(str, bad[:3]))}); it cannot be used"
        )
