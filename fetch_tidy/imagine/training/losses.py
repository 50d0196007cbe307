"""Losses of the arrangement objective: LSGAN terms, feature matching, the structural (latent) loss.

Total generator objective (thesis eq. 11, with a supervised term since the dataset is paired):
``sum_k L_GAN(G, D_k) + lambda1 * sum_k L_FM(G, D_k) + lambda2 * L_LATENT + lambda_ce * CE``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import torch
from torch.nn import functional as F

from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT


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


def separation_weights(instance: torch.Tensor, semantic: torch.Tensor, sigma: float) -> torch.Tensor:
    """(B, H, W) weights in [0, 1] of the pixels that keep neighbours of one class apart (U-Net's
    border weight, Ronneberger et al. 2015): ``exp(-(d1 + d2)^2 / (2 sigma^2))``, ``d1`` and ``d2`` a
    pixel's distances (px) to the nearest two objects of one class of the instance masks ``instance``
    (B, H, W; ids below ``SEG_FIRST_OBJECT`` are no object), the largest over classes; 0 where no
    class has two objects. The gap between two boxes of a class a few pixels apart weighs most."""
    from scipy.ndimage import distance_transform_edt

    inst, sem = instance.cpu().numpy(), semantic.cpu().numpy()
    out = np.zeros(inst.shape, np.float32)
    for i in range(len(inst)):
        by_class: dict[int, list[npt.NDArray[np.float64]]] = {}
        for obj in np.unique(inst[i]):
            if obj < SEG_FIRST_OBJECT:
                continue
            pix = inst[i] == obj
            cls = int(np.bincount(sem[i][pix]).argmax())
            if cls >= SEG_FIRST_OBJECT:
                by_class.setdefault(cls, []).append(distance_transform_edt(~pix))
        for dists in by_class.values():
            if len(dists) < 2:
                continue
            d12 = np.sort(np.stack(dists), 0)[:2].sum(0)  # each pixel's two nearest objects of the class
            out[i] = np.maximum(out[i], np.exp(-(d12**2) / (2 * sigma**2)))
    return torch.from_numpy(out)
