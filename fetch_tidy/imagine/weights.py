"""Weights files of the inference networks: export from a training run, load with checks.

A weights file (``*.pt``) holds the network's kind and settings, its state in float16, and
where it came from (stage, training settings, data, steps, wall time). The shipped ones live in
``fetch_tidy/imagine/weights/`` beside a model card (``*.md``) each.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torch import nn

from fetch_tidy.atomic import atomic_path
from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.models import build_model
from fetch_tidy.imagine.trainer import CHECKPOINT, read_checkpoint

FORMAT = "fetch-tidy-weights"
#: Folder of the shipped weights.
SHIPPED = Path(__file__).resolve().parent / "weights"


def export_weights(run: str | Path, out: str | Path, **meta: Any) -> Path:
    """Write the inference network of the training run in ``run`` to the weights file ``out``."""
    from fetch_tidy.imagine.stages import trainer_class

    path = Path(run) / CHECKPOINT
    if not path.exists():
        raise ConfigError(f"{run} holds no training checkpoint ({CHECKPOINT}); train a stage there first")
    state = read_checkpoint(path)
    cls = trainer_class(str(state.get("stage", "arrange")))
    cfg = cls.config_class(**state["config"])
    net_state = state["nets"][cls.inference_net]
    kwargs = cls.model_kwargs(cfg)
    data = _data_facts(state.get("data") or [], cfg.view, with_areas=cls.stage == "segment")
    payload = {
        "format": FORMAT,
        "kind": cls.model_kind,
        "kwargs": kwargs,
        "state_dict": {k: v.half() if v.is_floating_point() else v for k, v in net_state.items()},
        "stage": cls.stage,
        "config": state["config"],
        "data": state.get("data", []),
        **data,
        "steps": int(state["step"]),
        "seconds": state.get("seconds"),
        **meta,
    }
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:
        torch.save(payload, tmp)
    return out


def _data_facts(roots: list[str], view: str, with_areas: bool) -> dict[str, Any]:
    """Image size and tidy styles of the training data and, for the segmenter, the typical object
    areas that object counting uses (from the training split's instance masks)."""
    from fetch_tidy.data.dataset import PairDataset
    from fetch_tidy.imagine.metrics import object_areas

    if not roots:
        return {}
    parts = [PairDataset(r, "train", views=(view,)) for r in roots]
    facts: dict[str, Any] = {
        "size": list(parts[0].manifest["generation"]["size"]),
        "styles": [p.tidy_style for p in parts],
        "view": view,
    }
    if with_areas:
        masks, classes = [], []
        for p in parts:
            v = p.views[0]
            for i in p.pairs:
                pair = p.pair(i)
                for s in (0, 1):
                    masks.append(pair["instance"][s, v])
                    classes.append(pair["classes"])
        facts["object_area_px"] = object_areas(masks, classes)
    return facts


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
    if kind is not None and payload["kind"] != kind:
        raise ConfigError(f"{path} holds a {payload['kind']} network; a {kind} is needed here")
    net = build_model(payload["kind"], payload["kwargs"])
    try:
        net.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in payload["state_dict"].items()})
    except RuntimeError as exc:
        raise ConfigError(f"{path} does not fit its {payload['kind']} network: {str(exc).splitlines()[0]}") from None
    net.eval().to(device)
    meta = {k: v for k, v in payload.items() if k != "state_dict"}
    return net, meta
