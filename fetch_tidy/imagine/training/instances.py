"""Training of the instance stage: semantic mask -> object-centre heatmaps (CenterNet's focal loss).

Targets come from the dataset's instance masks: every object with at least
:data:`~fetch_tidy.counting.MIN_AREA` visible pixels is a Gaussian peak at the centroid of its
pixels on its class's heatmap. Both scenes of a pair are used, with their true masks; to count
the segmenter's masks as well, a share of the input masks is corrupted the way segmentation
errs (pixels on object boundaries flipped to a neighbour's class).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch.nn import functional as F

from fetch_tidy.counting import MIN_AREA
from fetch_tidy.imagine.networks.instances import InstanceNet
from fetch_tidy.imagine.training.trainer import SingleNetTrainer, TrainConfig
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES, SEG_FIRST_OBJECT


@dataclass(frozen=True)
class InstancesConfig(TrainConfig):
    """Instance-stage settings: U-Net width and levels, the peaks' spread, the boundary noise."""

    lr: float = 1e-3
    ngf: int = 8
    depth: int = 3
    sigma_px: float = 1.0
    boundary_noise: float = 0.3


def centre_targets(instance: torch.Tensor, semantic: torch.Tensor, sigma: float) -> torch.Tensor:
    """(B, n classes, H, W) heatmap targets in [0, 1] of instance masks (B, H, W): a Gaussian of
    ``sigma`` px at each visible object's pixel centroid, on its class's plane, 1 at the nearest pixel."""
    b, h, w = instance.shape
    n_obj = NUM_SEG_CLASSES - SEG_FIRST_OBJECT
    out = torch.zeros(b, n_obj, h, w)
    ys = torch.arange(h, dtype=torch.float32)[:, None]
    xs = torch.arange(w, dtype=torch.float32)[None, :]
    for i in range(b):
        for inst in instance[i].unique().tolist():
            if inst < SEG_FIRST_OBJECT:
                continue
            pix = instance[i] == inst
            if int(pix.sum()) < MIN_AREA:
                continue
            cls = int(semantic[i][pix].mode().values) - SEG_FIRST_OBJECT
            if not 0 <= cls < n_obj:
                continue
            py, px = pix.nonzero().float().mean(0).round()
            peak = torch.exp(-((ys - py) ** 2 + (xs - px) ** 2) / (2 * sigma**2))
            out[i, cls] = torch.maximum(out[i, cls], peak)
    return out


def focal_loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """CenterNet's penalty-reduced focal loss (alpha 2, beta 4), per object centre."""
    p = torch.sigmoid(logits).clamp(1e-4, 1 - 1e-4)
    pos = target >= 1 - 1e-6
    pos_loss = -(torch.log(p) * (1 - p) ** 2)[pos].sum()
    neg_loss = -(torch.log(1 - p) * p**2 * (1 - target) ** 4)[~pos].sum()
    return (pos_loss + neg_loss) / pos.sum().clamp(min=1)


def boundary_noise(mask: torch.Tensor, share: float, gen: torch.Generator) -> torch.Tensor:
    """``mask`` with about ``share`` of its class-boundary pixels given a neighbour's class."""
    pad = F.pad(mask[:, None].float(), (1, 1, 1, 1), mode="replicate")[:, 0]
    h, w = mask.shape[1:]
    shifted = [pad[:, 1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w].long() for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0))]
    pick = torch.randint(0, 4, mask.shape, generator=gen)
    neighbour = torch.stack(shifted).gather(0, pick[None])[0]
    flip = (neighbour != mask) & (torch.rand(mask.shape, generator=gen) < share)
    return torch.where(flip, neighbour, mask)


class InstancesTrainer(SingleNetTrainer):
    """Trains :class:`~fetch_tidy.imagine.networks.instances.InstanceNet` on both scenes of every pair."""

    stage = "instances"
    config_class = InstancesConfig
    curves = ("focal",)
    model_kind = "instances"
    data_keys = ("semantic", "instance")
    network = InstanceNet

    def train_step(self) -> dict[str, float]:
        cfg = self.cfg
        assert isinstance(cfg, InstancesConfig)
        self._seed_step()
        b = self.batch(self.step)
        semantic = torch.cat([b["messy_semantic"], b["tidy_semantic"]])
        instance = torch.cat([b["messy_instance"], b["tidy_instance"]])
        target = centre_targets(instance, semantic, cfg.sigma_px)
        gen = torch.Generator().manual_seed(cfg.seed * 1_000_003 + self.step)
        half = len(semantic) // 2  # the first half's masks get the segmenter's kind of errors
        noisy = torch.cat([boundary_noise(semantic[:half], cfg.boundary_noise, gen), semantic[half:]])
        loss = focal_loss(self.net(noisy), target)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        return self.record({"focal": loss})
