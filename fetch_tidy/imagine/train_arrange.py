"""Training of the semantic-level arrangement model: messy mask -> tidy mask (pix2pixHD + structural loss).

Per step, on a batch of pairs (one view):

* a mask autoencoder (:class:`StructureTextureEncoder` + a small decoder) learns to rebuild masks
  from their codes (cross-entropy); its encoder gives the structure codes of the latent loss;
* the multi-scale discriminators learn real (messy, tidy) from fake (messy, G(messy)) pairs (LSGAN);
* the latent discriminator learns the tidy mask's structure code from the generated one's, both
  conditioned on the messy mask's code (thesis eq. 10);
* the generator minimises ``L_GAN + lambda_fm L_FM + lambda_latent L_LATENT + lambda_ce CE`` (eq. 11
  plus a supervised term, since the pairs are known).

Batches are drawn from ``(seed, step)`` alone and every state (networks, optimisers, step, loss
log) is checkpointed atomically, so a resumed run continues exactly where it stopped.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F
from tqdm import tqdm

from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.losses import feature_matching, latent_loss_d, latent_loss_g, multiscale_gan
from fetch_tidy.imagine.pix2pixhd import GlobalGenerator, MultiscaleDiscriminator
from fetch_tidy.imagine.structure import LatentDiscriminator, StructureTextureEncoder
from fetch_tidy.scene.builder import NUM_SEG_CLASSES

CHECKPOINT = "checkpoint.pt"


@dataclass(frozen=True)
class ArrangeTrainConfig:
    """Settings of an arrangement training run (recorded in the checkpoint; a resume must match them,
    except ``steps`` and ``checkpoint_every``, so a run can be extended)."""

    steps: int = 20000
    batch: int = 8
    lr: float = 2e-4
    lambda_fm: float = 10.0
    lambda_latent: float = 1.0
    lambda_ce: float = 10.0
    ngf: int = 16
    ndf: int = 16
    view: str = "head"
    seed: int = 0
    checkpoint_every: int = 500

    def __post_init__(self) -> None:
        if self.steps < 1 or self.batch < 1 or self.checkpoint_every < 1 or self.lr <= 0:
            raise ConfigError("steps, batch and checkpoint_every must be >= 1 and lr > 0")
        if min(self.lambda_fm, self.lambda_latent, self.lambda_ce) < 0:
            raise ConfigError("loss weights must be >= 0 (lambda_latent=0 is the ablation without the structural loss)")


class _MaskDecoder(nn.Module):
    def __init__(self, s_ch: int, t_ch: int, ch: int = 32) -> None:
        super().__init__()
        self.texture = nn.Linear(t_ch, s_ch)
        layers: list[nn.Module] = [nn.Conv2d(s_ch, ch, 3, padding=1), nn.LeakyReLU(0.2, True)]
        for _ in range(3):
            layers += [nn.Upsample(scale_factor=2), nn.Conv2d(ch, ch, 3, padding=1), nn.LeakyReLU(0.2, True)]
        layers.append(nn.Conv2d(ch, NUM_SEG_CLASSES, 3, padding=1))
        self.net = nn.Sequential(*layers)

    def forward(self, s: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        return self.net(s + self.texture(t)[:, :, None, None])


def _fixed(cfg: dict[str, Any]) -> dict[str, Any]:
    """The settings a resumed run must share (the step budget and checkpoint interval may change)."""
    return {k: v for k, v in cfg.items() if k not in ("steps", "checkpoint_every")}


def one_hot(mask: torch.Tensor) -> torch.Tensor:
    """(B, H, W) class ids -> (B, C, H, W) float one-hot."""
    return F.one_hot(mask.clamp(0, NUM_SEG_CLASSES - 1), NUM_SEG_CLASSES).permute(0, 3, 1, 2).float()


class ArrangeTrainer:
    """Holds the networks and optimisers of a run in ``out`` and trains them (resuming if a checkpoint exists)."""

    def __init__(self, data: str | Path, out: str | Path, cfg: ArrangeTrainConfig) -> None:
        self.cfg = cfg
        self.out = Path(out)
        self.data = PairDataset(data, "train", views=(cfg.view,))
        torch.manual_seed(cfg.seed)
        c = NUM_SEG_CLASSES
        self.G = GlobalGenerator(c, c, ngf=cfg.ngf, n_down=3, n_blocks=4)
        self.D = MultiscaleDiscriminator(2 * c, ndf=cfg.ndf, n_scales=3)
        self.E = StructureTextureEncoder(c, ch=16, s_ch=8, t_ch=32)
        self.Dec = _MaskDecoder(8, 32)
        self.DL = LatentDiscriminator(s_ch=8)
        betas = (0.5, 0.999)
        self.opt_g = torch.optim.Adam(self.G.parameters(), lr=cfg.lr, betas=betas)
        self.opt_d = torch.optim.Adam([*self.D.parameters(), *self.DL.parameters()], lr=cfg.lr, betas=betas)
        self.opt_e = torch.optim.Adam([*self.E.parameters(), *self.Dec.parameters()], lr=cfg.lr, betas=betas)
        self.step = 0
        self.log: list[dict[str, float]] = []
        if (self.out / CHECKPOINT).exists():
            self._load()

    # ------------------------------------------------------------ checkpoints
    def _state(self) -> dict[str, Any]:
        nets = {k: getattr(self, k).state_dict() for k in ("G", "D", "E", "Dec", "DL")}
        opts = {k: getattr(self, k).state_dict() for k in ("opt_g", "opt_d", "opt_e")}
        return {"config": dataclasses.asdict(self.cfg), "step": self.step, "nets": nets, "opts": opts, "log": self.log}

    def save(self) -> Path:
        """Write the checkpoint atomically (temporary file, then rename)."""
        self.out.mkdir(parents=True, exist_ok=True)
        path = self.out / CHECKPOINT
        tmp = path.with_suffix(".tmp")
        torch.save(self._state(), tmp)
        os.replace(tmp, path)
        (self.out / "losses.json").write_text(json.dumps(self.log))
        plot_losses(self.log, self.out / "losses.png")
        return path

    def _load(self) -> None:
        path = self.out / CHECKPOINT
        try:
            state = torch.load(path, map_location="cpu", weights_only=False)
        except Exception as exc:  # torch raises many kinds on a damaged file
            raise ConfigError(
                f"checkpoint {path} cannot be read ({type(exc).__name__}); delete it to start over"
            ) from None
        if _fixed(state.get("config") or {}) != _fixed(dataclasses.asdict(self.cfg)):
            raise ConfigError(f"checkpoint {path} was made with other settings: {state.get('config')}")
        for k, sd in state["nets"].items():
            getattr(self, k).load_state_dict(sd)
        for k, sd in state["opts"].items():
            getattr(self, k).load_state_dict(sd)
        self.step = int(state["step"])
        self.log = list(state["log"])

    # --------------------------------------------------------------- training
    def _batch(self, step: int) -> tuple[torch.Tensor, torch.Tensor]:
        rng = np.random.default_rng([self.cfg.seed, step])
        idx = rng.integers(0, len(self.data), self.cfg.batch)
        items = [self.data[int(i)] for i in idx]
        messy = torch.stack([it["messy_semantic"] for it in items])
        tidy = torch.stack([it["tidy_semantic"] for it in items])
        return messy, tidy

    def train_step(self) -> dict[str, float]:
        """One step of every network; returns the step's losses."""
        cfg = self.cfg
        torch.manual_seed(cfg.seed * 1_000_003 + self.step)
        messy_ids, tidy_ids = self._batch(self.step)
        messy, tidy = one_hot(messy_ids), one_hot(tidy_ids)
        # Mask autoencoder (gives the structure codes).
        rec = torch.zeros(())
        for ids, x in ((messy_ids, messy), (tidy_ids, tidy)):
            s, t = self.E(x)
            rec = rec + F.cross_entropy(self.Dec(s, t), ids)
        self.opt_e.zero_grad()
        rec.backward()
        self.opt_e.step()
        # Discriminators.
        logits = self.G(messy)
        fake = torch.softmax(logits, 1)
        real_pair, fake_pair = torch.cat([messy, tidy], 1), torch.cat([messy, fake.detach()], 1)
        d_loss = 0.5 * (multiscale_gan(self.D(real_pair), True) + multiscale_gan(self.D(fake_pair), False))
        with torch.no_grad():
            cond, code_real = self.E(messy)[0], self.E(tidy)[0]
        code_fake = self.E(fake.detach())[0]
        dl_loss = latent_loss_d(self.DL(cond, code_real), self.DL(cond, code_fake.detach()))
        self.opt_d.zero_grad()
        (d_loss + dl_loss).backward()
        self.opt_d.step()
        # Generator.
        d_fake = self.D(torch.cat([messy, fake], 1))
        g_gan = multiscale_gan(d_fake, True)
        g_fm = feature_matching(d_fake, self.D(real_pair))
        g_lat = latent_loss_g(self.DL(cond, self.E(fake)[0])) if cfg.lambda_latent > 0 else torch.zeros(())
        g_ce = F.cross_entropy(logits, tidy_ids)
        g_loss = g_gan + cfg.lambda_fm * g_fm + cfg.lambda_latent * g_lat + cfg.lambda_ce * g_ce
        self.opt_g.zero_grad()
        g_loss.backward()
        self.opt_g.step()
        self.step += 1
        losses = {"g_gan": g_gan, "g_fm": g_fm, "g_latent": g_lat, "g_ce": g_ce}
        losses.update(d=d_loss, d_latent=dl_loss, autoencoder=rec)
        row = {"step": float(self.step), **{k: float(v.detach()) for k, v in losses.items()}}
        self.log.append(row)
        return row

    def train(self, progress: bool = True) -> None:
        """Train to ``cfg.steps``, checkpointing every ``cfg.checkpoint_every`` steps and at the end."""
        bar = tqdm(total=self.cfg.steps, initial=self.step, desc="arrange", disable=not progress)
        while self.step < self.cfg.steps:
            row = self.train_step()
            bar.update(1)
            bar.set_postfix(ce=f"{row['g_ce']:.3f}")
            if self.step % self.cfg.checkpoint_every == 0:
                self.save()
        bar.close()
        self.save()


def plot_losses(log: list[dict[str, float]], path: Path) -> None:
    """Loss curves of a run (PNG), smoothed over a window of 1 % of the steps."""
    if not log:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([r["step"] for r in log])
    fig, ax = plt.subplots(figsize=(7, 4))
    k = max(1, len(log) // 100)
    for key in ("g_ce", "g_gan", "g_fm", "g_latent", "d", "d_latent", "autoencoder"):
        v = np.array([r[key] for r in log])
        smooth = np.convolve(v, np.ones(k) / k, mode="valid")
        ax.plot(steps[k - 1 :], smooth, label=key)
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("loss")
    ax.set_title("arrangement training")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
