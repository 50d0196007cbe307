"""Training of the DOPE-style pose network: RGB -> belief maps of each object's projected cuboid
corners and centroid, and corner-to-centroid fields (MSE on both, as DOPE).

Targets come from the dataset's object poses and camera matrices: every messy and tidy image of
a pair is a training image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from tqdm import tqdm

from fetch_tidy.imagine.networks.keypoint_net import KeypointNet
from fetch_tidy.imagine.training.trainer import SingleNetTrainer, TrainConfig
from fetch_tidy.perception.keypoint_estimator import N_POINTS, project_keypoints, render_targets
from fetch_tidy.scene.catalog import OBJECT_NAMES


@dataclass(frozen=True)
class KeypointConfig(TrainConfig):
    """Pose-network settings: U-Net width and levels, and the weight of the field loss."""

    lr: float = 1e-3
    ngf: int = 16
    depth: int = 4
    field_weight: float = 0.5


class KeypointTrainer(SingleNetTrainer):
    """Trains :class:`~fetch_tidy.imagine.networks.keypoint_net.KeypointNet` on both scenes of every pair."""

    stage = "keypoints"
    config_class = KeypointConfig
    curves = ("belief", "field")
    model_kind = "keypoints"
    network = KeypointNet

    def build(self) -> None:
        super().build()
        # Every training image's key points, (part, pair index, scene) -> list of (9, 2), read once.
        self.keypoints: dict[tuple[int, int, int], list[np.ndarray]] = {}
        for part, data in enumerate(self.data.parts):
            for index, view in tqdm(data.items, desc=f"key points of {data.root.name}", leave=False):
                p = data.pair(index)
                K = p["intrinsics"][view]
                for scene in (0, 1):
                    T = p["extrinsics"][scene, view]
                    self.keypoints[(part, index, scene)] = [
                        project_keypoints(OBJECT_NAMES[int(c)], p["poses"][scene, slot], K, T)
                        for slot, c in enumerate(p["classes"])
                        if c >= 0
                    ]

    def train_step(self) -> dict[str, float]:
        self._seed_step()
        b = self.batch(self.step)
        rgb = torch.cat([b["messy_rgb"], b["tidy_rgb"]])
        size = (rgb.shape[-1], rgb.shape[-2])
        targets = [
            render_targets(self.keypoints[(int(part), int(index), scene)], size)
            for scene in (0, 1)
            for part, index in zip(b["part"], b["pair_index"], strict=True)
        ]
        target = torch.from_numpy(np.stack(targets))
        out = self.net(rgb)
        belief = ((out[:, :N_POINTS] - target[:, :N_POINTS]) ** 2).mean()
        near = (target[:, N_POINTS:] != 0).float()
        field = (((out[:, N_POINTS:] - target[:, N_POINTS:]) ** 2) * near).sum() / near.sum().clamp(min=1)
        # Belief peaks are small: scale so both terms start near 1.
        cfg = self.cfg
        assert isinstance(cfg, KeypointConfig)
        loss = 100 * belief + cfg.field_weight * field
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        return self.record({"belief": belief, "field": field})
