"""Every trainable goal-imagination stage and baseline, by the name ``fetch-tidy train`` takes.

One registry (:data:`STAGES`): a stage is its trainer (a ``"module:Class"`` path, imported only
when used) and a line of help. Another package adds one under the entry-point group
``fetch_tidy.stages``, its value the path of a :class:`Stage`.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from fetch_tidy import checks
from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.training.trainer import StageTrainer
from fetch_tidy.plugins import Registry


@dataclass(frozen=True)
class Stage:
    """A trainable stage: where its trainer lives and what it trains, in one line."""

    trainer: str
    help: str

    def load(self) -> type[StageTrainer]:
        module, _, name = self.trainer.partition(":")
        cls = getattr(importlib.import_module(module), name)
        if not (isinstance(cls, type) and issubclass(cls, StageTrainer)):
            raise ConfigError(f"{self.trainer} is not a StageTrainer")
        return cls


#: Stages by name, in pipeline order, then the baselines, then the DOPE-style pose network.
STAGES: Registry[Stage] = Registry("stage", group="fetch_tidy.stages", entry_type=Stage)
for _name, _trainer, _help in (
    ("segment", "segment:SegmentTrainer", "messy RGB -> semantic mask (U-Net, cross-entropy)"),
    ("instances", "instances:InstancesTrainer", "semantic mask -> object-centre heatmaps (CenterNet-style counting)"),
    (
        "arrange",
        "arrange:ArrangeTrainer",
        "messy mask -> tidy mask (pix2pixHD + structural loss; --no-latent is the ablation)",
    ),
    (
        "place",
        "arranger_parts:PlaceTrainer",
        "the arranger's placer alone (--resume-from an arranger; its generator is kept)",
    ),
    (
        "pack",
        "arranger_parts:PackTrainer",
        "the arranger's line packing alone (--resume-from an arranger): each line style's numbers, fitted",
    ),
    ("texture", "texture:TextureTrainer", "tidy mask + messy RGB -> tidy RGB (swapping autoencoder + co-occurrence D)"),
    ("pix2pix", "baselines:Pix2PixTrainer", "baseline: messy RGB -> tidy RGB directly (U-Net + PatchGAN)"),
    ("cyclegan", "baselines:CycleGANTrainer", "baseline: messy <-> tidy RGB, unpaired (CycleGAN)"),
    (
        "keypoints",
        "keypoints:KeypointTrainer",
        "pose estimation: RGB -> DOPE-style cuboid belief maps and corner fields",
    ),
):
    STAGES.register(_name, Stage(f"fetch_tidy.imagine.training.{_trainer}", _help))


def trainer_class(stage: str) -> type[StageTrainer]:
    """The trainer of ``stage``; raise listing the stages if unknown."""
    checks.choice("stage", stage, STAGES.names())
    return STAGES.get(stage).load()
