"""Losses of the arrangement objective: LSGAN terms, feature matching, the structural (latent) loss.

Total generator objective (thesis eq. 11, with a supervised term since the dataset is paired):
``sum_k L_GAN(G, D_k) + lambda1 * sum_k L_FM(G, D_k) + lambda2 * L_LATENT + lambda_ce * CE``.
"""

from __future__ import annotations

import torch
from torch.nn import functional as F


def lsgan(logits: torch.Tensor, real: bool) -> torch.Tensor:
    """Least-squares GAN loss of one discriminator output (pix2pixHD's choice)."""
    target = torch.ones_like(logits) if real else torch.zeros_like(logits)
    return F.mse_loss(logits, target)


def multiscale_gan(outputs: list[list[torch.Tensor]], real: bool) -> torch.Tensor:
    """Sum over scales of the LSGAN loss on each scale's final logits."""
    return sum((lsgan(feats[-1], real) for feats in outputs), torch.zeros(()))


def feature_matching(fake: list[list[torch.Tensor]], real: list[list[torch.Tensor]]) -> torch.Tensor:
    """pix2pixHD's L_FM: L1 between the discriminators' intermediate features of fake and real, per layer and scale."""
    total = torch.zeros(())
    for f_scale, r_scale in zip(fake, real, strict=True):
        for f, r in zip(f_scale[:-1], r_scale[:-1], strict=True):
            total = total + F.l1_loss(f, r.detach()) / (len(f_scale) - 1)
    return total / len(fake)


def latent_loss_d(d_real: torch.Tensor, d_fake: torch.Tensor) -> torch.Tensor:
    """The structural discriminator's side of L_LATENT (non-saturating logistic form of eq. 10)."""
    return F.softplus(-d_real).mean() + F.softplus(d_fake).mean()


def latent_loss_g(d_fake: torch.Tensor) -> torch.Tensor:
    """The generator's side of L_LATENT: make the generated structure code pass as the ground truth's."""
    return F.softplus(-d_fake).mean()
