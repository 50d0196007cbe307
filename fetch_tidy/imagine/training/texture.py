"""Training of the texture stage: tidy mask + messy RGB -> tidy RGB (swapping autoencoder).

The thesis's objective ``L_rec + 0.5 L_GAN,rec + 0.5 L_GAN,swap + L_CooccurGAN``, where here

* ``L_rec`` is L1 of two reconstructions that have ground truth: the messy image from its own
  mask and texture code, and (paired data) the tidy image from the tidy mask and the messy
  image's texture code;
* ``L_GAN,rec`` / ``L_GAN,swap``: a patch discriminator (LSGAN) on those reconstructions and on
  swaps: another pair's tidy mask painted with this image's texture code (no ground truth);
* ``L_CooccurGAN``: the co-occurrence discriminator must not tell patches of the swap from
  patches of the texture source image, given reference patches of that source.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
from torch.nn import functional as F

from fetch_tidy.imagine.networks.pix2pixhd import PatchDiscriminator
from fetch_tidy.imagine.networks.swapping import CooccurrenceDiscriminator, random_patches
from fetch_tidy.imagine.networks.tensors import to_signed
from fetch_tidy.imagine.networks.texture import TextureRestorer
from fetch_tidy.imagine.training.losses import lsgan
from fetch_tidy.imagine.training.trainer import StageTrainer, TrainConfig


@dataclass(frozen=True)
class TextureConfig(TrainConfig):
    """Texture settings: loss weights (the thesis's 1 / 0.5 / 0.5 / 1) and widths."""

    lambda_rec: float = 1.0
    lambda_gan_rec: float = 0.5
    lambda_gan_swap: float = 0.5
    lambda_cooccur: float = 1.0
    ch: int = 64
    patch: int = 24
    n_refs: int = 4


class TextureTrainer(StageTrainer):
    """Trains :class:`~fetch_tidy.imagine.networks.texture.TextureRestorer`."""

    stage = "texture"
    config_class = TextureConfig
    nets = ("G", "D", "Dco")
    opts = ("opt_g", "opt_d")
    curves = ("rec", "gan_rec", "gan_swap", "cooccur", "d", "d_cooccur")
    inference_net = "G"
    model_kind = "texture"

    @staticmethod
    def model_kwargs(cfg: Any) -> dict[str, Any]:
        return {"ch": cfg.ch}

    def build(self) -> None:
        self.G = TextureRestorer(**self.model_kwargs(self.cfg))
        self.D = PatchDiscriminator(3, ndf=32, n_layers=3)
        self.Dco = CooccurrenceDiscriminator()
        self.opt_g = self.adam(self.G.parameters(), self.cfg.lr)
        self.opt_d = self.adam([*self.D.parameters(), *self.Dco.parameters()], self.cfg.lr)

    def train_step(self) -> dict[str, float]:
        cfg = self.cfg
        assert isinstance(cfg, TextureConfig)
        self._seed_step()
        b = self.batch(self.step)
        messy, tidy = to_signed(b["messy_rgb"]), to_signed(b["tidy_rgb"])
        t = self.G.texture(messy)
        rec_messy = self.G.paint(b["messy_semantic"], t)
        rec_tidy = self.G.paint(b["tidy_semantic"], t)
        swap = self.G.paint(b["tidy_semantic"].roll(1, 0), t)  # another pair's structure, this texture
        gen = torch.Generator().manual_seed(cfg.seed * 7919 + self.step)
        refs = random_patches(messy, cfg.n_refs, cfg.patch, gen)

        def cooc(img: torch.Tensor) -> torch.Tensor:
            return self.Dco(random_patches(img, 1, cfg.patch, gen)[:, 0], refs)

        # Discriminators.
        d = 0.5 * (
            lsgan(self.D(torch.cat([messy, tidy]))[-1], True)
            + lsgan(self.D(torch.cat([rec_messy, rec_tidy, swap]).detach())[-1], False)
        )
        d_co = F.softplus(-cooc(messy)).mean() + F.softplus(cooc(swap.detach())).mean()
        self.opt_d.zero_grad()
        (d + d_co).backward()
        self.opt_d.step()
        # Generator.
        rec = F.l1_loss(rec_messy, messy) + F.l1_loss(rec_tidy, tidy)
        gan_rec = lsgan(self.D(torch.cat([rec_messy, rec_tidy]))[-1], True)
        gan_swap = lsgan(self.D(swap)[-1], True)
        co = F.softplus(-cooc(swap)).mean()
        g = (
            cfg.lambda_rec * rec
            + cfg.lambda_gan_rec * gan_rec
            + cfg.lambda_gan_swap * gan_swap
            + cfg.lambda_cooccur * co
        )
        self.opt_g.zero_grad()
        g.backward()
        self.opt_g.step()
        return self.record(
            {"rec": rec, "gan_rec": gan_rec, "gan_swap": gan_swap, "cooccur": co, "d": d, "d_cooccur": d_co}
        )
