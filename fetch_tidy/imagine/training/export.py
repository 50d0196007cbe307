"""Export a training run's inference network as a weights file (the training side of the weights files).

A weights file (``*.pt``) holds the network's kind and settings (a styled network's ``style_names``
among them), the object classes it learned, its float32 state in float16 (float64 tensors, such
as a line packing's fitted numbers, as they are), and where it came from (stage, training
settings, data, steps, wall time; for a run that started from another weights file, that file's
own story under ``started_from``). :func:`fetch_tidy.imagine.weights.load_weights`
reads it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from fetch_tidy.atomic import write_torch
from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.checkpoints import CHECKPOINT, read_checkpoint
from fetch_tidy.imagine.weights import FORMAT
from fetch_tidy.scene.catalog import OBJECT_NAMES


def export_weights(run: str | Path, out: str | Path, **meta: Any) -> Path:
    """Write the inference network of the training run in ``run`` to the weights file ``out``."""
    from fetch_tidy.imagine.training.stages import trainer_class

    path = Path(run) / CHECKPOINT
    if not path.exists():
        raise ConfigError(f"{run} holds no training checkpoint ({CHECKPOINT}); train a stage there first")
    state = read_checkpoint(path)
    cls = trainer_class(str(state.get("stage", "arrange")))
    cfg = cls.config_class(**state["config"])
    net_state = state["nets"][cls.inference_net]
    kwargs = cls.model_kwargs(cfg)
    # The data as the run found it (its folders' absolute paths: an export from another folder reads
    # the same sets), recorded as it was given.
    roots = state.get("data_resolved") or state.get("data") or []
    data = _data_facts(list(roots), cfg.view, with_areas=cls.stage == "segment")
    payload = {
        "format": FORMAT,
        "kind": cls.model_kind,
        "kwargs": kwargs,
        "classes": list(OBJECT_NAMES),
        "state_dict": {k: v.half() if v.dtype == torch.float32 else v for k, v in net_state.items()},
        "stage": cls.stage,
        "config": state["config"],
        "data": state.get("data", []),
        **data,
        "steps": int(state["step"]),
        "seconds": state.get("seconds"),
        **meta,
    }
    origin = state["config"].get("init_from")
    if origin and Path(origin).exists():  # a run that started from weights keeps their story
        from fetch_tidy.imagine.weights import load_weights

        _, source = load_weights(origin)
        payload["started_from"] = {"file": Path(origin).name, **source}
        if cls.keeps_learned_styles and source.get("styles"):
            payload["styles"] = list(dict.fromkeys([*source["styles"], *payload.get("styles", [])]))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_torch(out, payload)
    return out


def _data_facts(roots: list[str], view: str, with_areas: bool) -> dict[str, Any]:
    """Image size and tidy styles of the training data and, for the segmenter, the typical object
    areas that object counting uses (from the training split's instance masks)."""
    from fetch_tidy.data.dataset import PairDataset
    from fetch_tidy.imagine.evaluation.metrics import object_areas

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
