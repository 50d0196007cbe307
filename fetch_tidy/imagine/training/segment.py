"""Training of the segmentation stage: RGB -> semantic mask (per-pixel cross-entropy).

Both images of a pair are used: messy and tidy scenes are the same kind of picture to a segmenter.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch.nn import functional as F

from fetch_tidy.imagine.networks.segmenter import Segmenter
from fetch_tidy.imagine.training.trainer import SingleNetTrainer, TrainConfig


@dataclass(frozen=True)
class SegmentConfig(TrainConfig):
    """Segmentation settings: U-Net width and levels."""

    lr: float = 1e-3
    ngf: int = 16
    depth: int = 4


class SegmentTrainer(SingleNetTrainer):
    """Trains :class:`~fetch_tidy.imagine.networks.segmenter.Segmenter` on both scenes of every pair."""

    stage = "segment"
    config_class = SegmentConfig
    curves = ("ce",)
    model_kind = "segmenter"
    network = Segmenter

    def train_step(self) -> dict[str, float]:
        self._seed_step()
        b = self.batch(self.step)
        rgb = torch.cat([b["messy_rgb"], b["tidy_rgb"]])
        mask = torch.cat([b["messy_semantic"], b["tidy_semantic"]])
        loss = F.cross_entropy(self.net(rgb), mask)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        return self.record({"ce": loss})
