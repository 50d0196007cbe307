"""Every trainable goal-imagination stage and baseline, by the name ``fetch-tidy train`` takes."""

from __future__ import annotations

import importlib

from fetch_tidy import checks
from fetch_tidy.imagine.training.trainer import StageTrainer

#: Where each stage's trainer lives (imported only when used).
_TRAINERS = {
    "segment": "fetch_tidy.imagine.training.segment:SegmentTrainer",
    "arrange": "fetch_tidy.imagine.training.arrange:ArrangeTrainer",
    "texture": "fetch_tidy.imagine.training.texture:TextureTrainer",
    "pix2pix": "fetch_tidy.imagine.training.baselines:Pix2PixTrainer",
    "cyclegan": "fetch_tidy.imagine.training.baselines:CycleGANTrainer",
    "keypoints": "fetch_tidy.imagine.training.keypoints:KeypointTrainer",
}


#: Stage names, in pipeline order, then the baselines, then the DOPE-style pose network.
STAGES = ("segment", "arrange", "texture", "pix2pix", "cyclegan", "keypoints")

#: One line per stage, for the command line's help.
STAGE_HELP = {
    "segment": "messy RGB -> semantic mask (U-Net, cross-entropy)",
    "arrange": "messy mask -> tidy mask (pix2pixHD + structural loss; --no-latent is the ablation)",
    "texture": "tidy mask + messy RGB -> tidy RGB (swapping autoencoder + co-occurrence D)",
    "pix2pix": "baseline: messy RGB -> tidy RGB directly (U-Net + PatchGAN)",
    "cyclegan": "baseline: messy <-> tidy RGB, unpaired (CycleGAN)",
    "keypoints": "pose estimation: RGB -> DOPE-style cuboid belief maps and corner fields",
}


def trainer_class(stage: str) -> type[StageTrainer]:
    """The trainer of ``stage``; raise listing the stages if unknown."""
    checks.choice("stage", stage, STAGES)
    module, name = _TRAINERS[stage].split(":")
    cls = getattr(importlib.import_module(module), name)
    assert issubclass(cls, StageTrainer)
    return cls
