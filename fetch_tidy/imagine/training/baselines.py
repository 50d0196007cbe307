"""Training of the thesis's baselines: pix2pix (paired, messy RGB -> tidy RGB) and CycleGAN (unpaired).

Both take the tidy style as constant input planes, like the arrangement stage, so that one model
serves every style in its data.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
from torch.nn import functional as F

from fetch_tidy.imagine.networks.pix2pixhd import PatchDiscriminator
from fetch_tidy.imagine.networks.tensors import style_planes, to_signed
from fetch_tidy.imagine.networks.translator import Translator
from fetch_tidy.imagine.training.losses import lsgan
from fetch_tidy.imagine.training.trainer import StageTrainer, TrainConfig
from fetch_tidy.scene.tidy import STYLES


@dataclass(frozen=True)
class Pix2PixConfig(TrainConfig):
    """pix2pix settings: L1 weight 100 as in pix2pix."""

    lambda_l1: float = 100.0
    ngf: int = 16


class Pix2PixTrainer(StageTrainer):
    """U-Net generator + conditional PatchGAN (LSGAN), L1 to the ground-truth tidy image."""

    stage = "pix2pix"
    config_class = Pix2PixConfig
    nets = ("G", "D")
    opts = ("opt_g", "opt_d")
    curves = ("l1", "g_gan", "d")
    inference_net = "G"
    model_kind = "translator"

    @staticmethod
    def model_kwargs(cfg: Any) -> dict[str, Any]:
        return {"arch": "unet", "ngf": cfg.ngf, "styled": True, "style_names": list(STYLES.names())}

    def build(self) -> None:
        self.G = Translator(**self.model_kwargs(self.cfg))
        self.D = PatchDiscriminator(6 + len(STYLES.names()), ndf=32, n_layers=3)
        self.opt_g = self.adam(self.G.parameters(), self.cfg.lr)
        self.opt_d = self.adam(self.D.parameters(), self.cfg.lr)

    def train_step(self) -> dict[str, float]:
        cfg = self.cfg
        assert isinstance(cfg, Pix2PixConfig)
        self._seed_step()
        b = self.batch(self.step)
        messy, tidy = b["messy_rgb"], b["tidy_rgb"]
        cond = torch.cat([to_signed(messy), style_planes(b["style"], *messy.shape[-2:])], 1)
        fake = self.G(messy, b["style"])
        d = 0.5 * (
            lsgan(self.D(torch.cat([cond, to_signed(tidy)], 1))[-1], True)
            + lsgan(self.D(torch.cat([cond, to_signed(fake).detach()], 1))[-1], False)
        )
        self.opt_d.zero_grad()
        d.backward()
        self.opt_d.step()
        g_gan = lsgan(self.D(torch.cat([cond, to_signed(fake)], 1))[-1], True)
        l1 = F.l1_loss(fake, tidy)
        self.opt_g.zero_grad()
        (g_gan + cfg.lambda_l1 * l1).backward()
        self.opt_g.step()
        return self.record({"l1": l1, "g_gan": g_gan, "d": d})


@dataclass(frozen=True)
class CycleGANConfig(TrainConfig):
    """CycleGAN settings: cycle weight 10 and identity weight 5 (0.5 x cycle), as in CycleGAN."""

    lambda_cycle: float = 10.0
    lambda_identity: float = 5.0
    ngf: int = 16


class CycleGANTrainer(StageTrainer):
    """Residual generators messy -> tidy (styled) and tidy -> messy, a PatchGAN per domain (LSGAN).

    Messy and tidy images of a batch come from independent draws: it never sees a pair.
    """

    stage = "cyclegan"
    config_class = CycleGANConfig
    nets = ("G", "F", "D_tidy", "D_messy")
    opts = ("opt_g", "opt_d")
    curves = ("cycle", "g_gan", "identity", "d")
    inference_net = "G"
    model_kind = "translator"

    @staticmethod
    def model_kwargs(cfg: Any) -> dict[str, Any]:
        return {"arch": "resnet", "ngf": cfg.ngf, "styled": True, "style_names": list(STYLES.names())}

    def build(self) -> None:
        assert isinstance(self.cfg, CycleGANConfig)
        self.G = Translator(**self.model_kwargs(self.cfg))
        self.F = Translator(arch="resnet", ngf=self.cfg.ngf, styled=False)
        self.D_tidy = PatchDiscriminator(3 + len(STYLES.names()), ndf=32, n_layers=3)  # told the style it should see
        self.D_messy = PatchDiscriminator(3, ndf=32, n_layers=3)
        self.opt_g = self.adam([*self.G.parameters(), *self.F.parameters()], self.cfg.lr)
        self.opt_d = self.adam([*self.D_tidy.parameters(), *self.D_messy.parameters()], self.cfg.lr)

    def train_step(self) -> dict[str, float]:
        cfg = self.cfg
        assert isinstance(cfg, CycleGANConfig)
        self._seed_step()
        a, bt = self.batch(self.step, 0), self.batch(self.step, 1)  # unpaired: two independent draws
        messy, tidy, sty_a, sty_b = a["messy_rgb"], bt["tidy_rgb"], a["style"], bt["style"]
        hw = messy.shape[-2:]

        def d_tidy(img: torch.Tensor, sty: torch.Tensor) -> torch.Tensor:
            return self.D_tidy(torch.cat([to_signed(img), style_planes(sty, *hw)], 1))[-1]

        fake_tidy = self.G(messy, sty_a)
        fake_messy = self.F(tidy)
        d = 0.5 * (
            lsgan(d_tidy(tidy, sty_b), True)
            + lsgan(d_tidy(fake_tidy.detach(), sty_a), False)
            + lsgan(self.D_messy(to_signed(messy))[-1], True)
            + lsgan(self.D_messy(to_signed(fake_messy.detach()))[-1], False)
        )
        self.opt_d.zero_grad()
        d.backward()
        self.opt_d.step()
        g_gan = lsgan(d_tidy(fake_tidy, sty_a), True) + lsgan(self.D_messy(to_signed(fake_messy))[-1], True)
        cycle = F.l1_loss(self.F(fake_tidy), messy) + F.l1_loss(self.G(fake_messy, sty_b), tidy)
        identity = F.l1_loss(self.G(tidy, sty_b), tidy) + F.l1_loss(self.F(messy), messy)
        self.opt_g.zero_grad()
        (g_gan + cfg.lambda_cycle * cycle + cfg.lambda_identity * identity).backward()
        self.opt_g.step()
        return self.record({"cycle": cycle, "g_gan": g_gan, "identity": identity, "d": d})
