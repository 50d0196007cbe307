"""Training of the semantic-level arrangement model: messy mask -> tidy mask (pix2pixHD + structural loss).

Per step, on a batch of pairs (one view, one or more tidy styles):

* the placer (:class:`~fetch_tidy.imagine.networks.placer.Placer`) learns where each object of a pair lies
  in its tidy image (mean squared error of the places, ``place_updates`` times a step on
  ``place_batch`` pairs drawn apart from the batch, with its own optimiser at ``place_lr``, decayed
  on a cosine to 2 % of it over ``place_decay_steps`` steps, then held there: a small network
  over a few tokens a pair, so many pairs cost little); the generator's placement input is the
  batch's true places, jittered by ``place_jitter_px``, so that it learns to draw one object at
  each place and to bear the placer's small errors (at inference it gets the placer's places);
* a mask autoencoder (:class:`StructureTextureEncoder` + a small decoder) learns to rebuild masks
  from their codes (cross-entropy); its encoder gives the structure codes of the latent loss;
* the multi-scale discriminators learn real (input, tidy) from fake (input, G(input)) pairs (LSGAN),
  where the input is the messy mask with the tidy style, pixel coordinates and placement map;
* the latent discriminator learns the tidy mask's structure code from the generated one's, both
  conditioned on the messy mask's code (thesis eq. 10);
* the generator minimises ``L_GAN + lambda_fm L_FM + lambda_latent L_LATENT + lambda_ce CE`` (eq. 11
  plus a supervised term, since the pairs are known).
  ``lambda_latent=0`` is the ablation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F
from tqdm import tqdm

from fetch_tidy import checks
from fetch_tidy.errors import ConfigError
from fetch_tidy.geometry import quat_yaw
from fetch_tidy.imagine.networks.arranger import Arranger
from fetch_tidy.imagine.networks.packing import PER_STYLE
from fetch_tidy.imagine.networks.pix2pixhd import NORMS, MultiscaleDiscriminator
from fetch_tidy.imagine.networks.structure import LatentDiscriminator, StructureTextureEncoder
from fetch_tidy.imagine.networks.tensors import one_hot
from fetch_tidy.imagine.networks.tokens import MAX_COUNT, SCENE_FEATURES, placement_planes
from fetch_tidy.imagine.training.fit_packing import PackFit, fit_headings, fit_style
from fetch_tidy.imagine.training.losses import (
    feature_matching,
    latent_loss_d,
    latent_loss_g,
    multiscale_gan,
    separation_weights,
)
from fetch_tidy.imagine.training.pair_tokens import pair_objects
from fetch_tidy.imagine.training.trainer import StageTrainer, TrainConfig
from fetch_tidy.scene.catalog import NUM_SEG_CLASSES, OBJECT_NAMES, SEG_FIRST_OBJECT
from fetch_tidy.scene.tidy import STYLES


@dataclass(frozen=True)
class ArrangeTrainConfig(TrainConfig):
    """Arrangement settings: loss weights (thesis lambda1 = lambda_fm, lambda2 = lambda_latent) and widths.

    ``line_order``: the placer learns an order key per style and class (see
    :class:`~fetch_tidy.imagine.networks.placer.Placer`; off by default: on the validation split it
    helped a held-out style and hurt counts past the trained range). ``fresh_placer``: with
    ``init_from``, the placer starts anew and only the generator comes from the file (a placer of
    other settings, e.g. with a line order, then learns from the start). ``packing``: the arranger
    also has a :class:`~fetch_tidy.imagine.networks.packing.LinePacking`, fitted at the run's first
    step to each of its data's styles it has no fit for (:func:`fit_style`); a style the packing
    does not explain keeps the placer's places."""

    lr: float = 5e-4
    lambda_fm: float = 10.0
    lambda_latent: float = 1.0
    lambda_ce: float = 10.0
    ngf: int = 16
    ndf: int = 16
    global_context: bool = True
    norm: str = "batch"
    place_lr: float = 1e-3
    place_batch: int = 256
    place_updates: int = 4
    place_decay_steps: int = 2000
    place_jitter_px: float = 1.0
    object_weight: float = 5.0
    separation_weight: float = 0.0
    separation_sigma_px: float = 3.0
    reads_scene: bool = True
    line_order: bool = False
    fresh_placer: bool = False
    packing: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        checks.choice("norm", self.norm, NORMS)
        if min(self.place_batch, self.place_updates, self.place_decay_steps) < 1 or self.place_lr <= 0:
            raise ConfigError("place_batch, place_updates and place_decay_steps must be >= 1 and place_lr > 0")
        weights = (self.lambda_fm, self.lambda_latent, self.lambda_ce, self.object_weight, self.place_jitter_px)
        if min(*weights, self.separation_weight) < 0:
            raise ConfigError("loss weights must be >= 0 (lambda_latent=0 is the ablation without the structural loss)")
        if self.separation_sigma_px <= 0:
            raise ConfigError(f"separation_sigma_px {self.separation_sigma_px}: must be > 0 (pixels)")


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


class ArrangeTrainer(StageTrainer):
    """Trains :class:`~fetch_tidy.imagine.networks.arranger.Arranger` with the thesis's objective."""

    stage = "arrange"
    config_class = ArrangeTrainConfig
    nets: ClassVar[tuple[str, ...]] = ("G", "D", "E", "Dec", "DL")
    opts: ClassVar[tuple[str, ...]] = ("opt_g", "opt_d", "opt_e", "opt_p")
    curves: ClassVar[tuple[str, ...]] = ("g_ce", "g_gan", "g_fm", "g_latent", "place", "d", "d_latent", "autoencoder")
    inference_net = "G"
    model_kind = "arranger"
    data_keys = ("rgb", "semantic", "instance")  # instances: the separation weight's objects
    _packing_tried = False  # the line packing is fitted at a run's first step (on resume too)

    @staticmethod
    def model_kwargs(cfg: Any) -> dict[str, Any]:
        return {
            "ngf": cfg.ngf,
            "global_context": cfg.global_context,
            "norm": cfg.norm,
            "style_names": list(STYLES.names()),
            "reads_scene": cfg.reads_scene,
            "line_order": cfg.line_order,
            "packing": cfg.packing,
        }

    def build(self) -> None:
        cfg = self.cfg
        assert isinstance(cfg, ArrangeTrainConfig)
        c = NUM_SEG_CLASSES
        self.G = Arranger(**self.model_kwargs(cfg))
        self.D = MultiscaleDiscriminator(self.G.in_channels + c, ndf=cfg.ndf, n_scales=3)
        self.E = StructureTextureEncoder(c, ch=16, s_ch=8, t_ch=32)
        self.Dec = _MaskDecoder(8, 32)
        self.DL = LatentDiscriminator(s_ch=8)
        self.opt_g = self.adam([p for n, p in self.G.named_parameters() if not n.startswith("placer.")], cfg.lr)
        self.opt_p = torch.optim.Adam(self.G.placer.parameters(), lr=cfg.place_lr)
        self.opt_d = self.adam([*self.D.parameters(), *self.DL.parameters()], cfg.lr)
        self.opt_e = self.adam([*self.E.parameters(), *self.Dec.parameters()], cfg.lr)
        # Object pixels are a few percent of a mask: weigh them up in the supervised term.
        self.ce_weight = torch.ones(c)
        self.ce_weight[SEG_FIRST_OBJECT:] = cfg.object_weight
        # Each object's place in the tidy image (the placer's targets and the generator's placement
        # input in training) and where it stands in the messy one, per (dataset part, pair index).
        self.places = self._pair_objects()
        self.place_keys = sorted(self.places)

    def adapt(self, state: dict[str, torch.Tensor], payload: dict[str, Any]) -> dict[str, torch.Tensor]:
        """Fit a shipped arranger to this run's styles: the style inputs of a style it learned (one of
        its training data's) keep their weights; any other style's start as the mean of the learned ones."""
        from fetch_tidy.imagine.weights import LEGACY_STYLE_NAMES

        old = list(payload["kwargs"].get("style_names") or LEGACY_STYLE_NAMES)
        learned = set(payload.get("styles") or old) & set(old)
        new = list(self.G.style_names)
        c, n_obj = NUM_SEG_CLASSES, NUM_SEG_CLASSES - SEG_FIRST_OBJECT
        out = dict(state)
        # The generator's first convolution: style planes are input channels c .. c + n_styles.
        key = next(k for k in state if k.endswith(".weight") and state[k].dim() == 4)
        out[key] = _expand(state[key], 1, c, old, new, learned)
        # The placer's scene input: counts (n_obj * (MAX_COUNT + 2)), then the style one-hot.
        at = n_obj * (MAX_COUNT + 2)
        out["placer.scene.weight"] = _expand(state["placer.scene.weight"], 1, at, old, new, learned)
        # The line order's keys, a class-long block per style: a style the file never learned has none yet.
        if "placer.key.weight" in state:
            keys = state["placer.key.weight"].reshape(len(old), n_obj)
            blocks = [keys[old.index(n)] if n in learned else torch.zeros(n_obj) for n in new]
            out["placer.key.weight"] = torch.stack(blocks).reshape(-1, 1)
        assert isinstance(self.cfg, ArrangeTrainConfig)
        if "packing.fitted" in state:  # a style's fitted numbers go with its name
            fitted = state["packing.fitted"]
            for name in (n for n in PER_STYLE if f"packing.{n}" in state):  # an older file lacks headings
                v = state[f"packing.{name}"]
                rows = [v[old.index(n)] if n in old and fitted[old.index(n)] else torch.zeros_like(v[0]) for n in new]
                out[f"packing.{name}"] = torch.stack(rows)
        if self.cfg.fresh_placer:  # only the generator comes from the file
            out = {k: v for k, v in out.items() if not k.startswith("placer.")}
        return out

    def new_parameters(self, payload: dict[str, Any]) -> tuple[str, ...]:
        assert isinstance(self.cfg, ArrangeTrainConfig)
        if self.cfg.fresh_placer:
            return ("placer.",)
        new: tuple[str, ...] = ("placer.where.",) if self.G.reads_scene else ()
        new += ("packing.",) if self.G.packing is not None else ()
        return new + (("placer.key.", "placer.ordered.", "placer.length") if self.G.placer.line_order else ())

    def _pair_objects(self) -> dict[tuple[int, int], tuple[list[int], list[int], list[tuple[float, float]], Any]]:
        out = {}
        for part, ds in enumerate(self.data.parts):
            v = ds.views[0]
            for i in ds.pairs:
                pair = ds.pair(i)
                out[(part, i)] = pair_objects(pair["instance"][:, v], pair["semantic"][0, v], pair["classes"])
        return out

    def _tokens(
        self, keys: list[tuple[int, int]]
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """(image index, class, rank, true place, per-scene counts, scene features) of the objects of some pairs."""
        n_obj = NUM_SEG_CLASSES - SEG_FIRST_OBJECT
        img, cls, rank, xy, where = [], [], [], [], []
        counts = torch.zeros(len(keys), n_obj, dtype=torch.long)
        for k, key in enumerate(keys):
            c, r, p, f = self.places[key]
            img += [k] * len(c)
            cls += c
            rank += r
            xy += p
            where.append(f)
            for ci in c:
                counts[k, ci] += 1
        img_t, cls_t, rank_t = (torch.tensor(v, dtype=torch.long) for v in (img, cls, rank))
        xy_t = torch.tensor(xy, dtype=torch.float32).reshape(-1, 2)
        where_t = torch.from_numpy(np.concatenate(where)) if where else torch.zeros(0, SCENE_FEATURES)
        return img_t, cls_t, rank_t, xy_t, counts.clamp(0, MAX_COUNT), where_t

    def _train_placer(self) -> torch.Tensor:
        """``place_updates`` placer updates, each on ``place_batch`` pairs drawn from ``(seed, step)``;
        the last update's loss."""
        cfg = self.cfg
        assert isinstance(cfg, ArrangeTrainConfig)
        keys = self.place_keys
        # The rate follows from the step alone (not from the run's length, which a resume may
        # extend), so a resumed run continues it exactly.
        decay = 0.5 * (1 + math.cos(math.pi * min(self.step / cfg.place_decay_steps, 1.0)))
        for group in self.opt_p.param_groups:
            group["lr"] = cfg.place_lr * (0.02 + 0.98 * decay)
        loss = torch.zeros(())
        for u in range(cfg.place_updates):
            rng = np.random.default_rng([cfg.seed, self.step, 2, u])
            if cfg.balance_parts:  # a folder first, then a pair in it
                parts = [p for p in range(len(self.data.parts)) if self.data.parts[p].pairs]
                drawn = []
                for part in rng.choice(parts, cfg.place_batch):
                    pairs = self.data.parts[int(part)].pairs
                    drawn.append((int(part), pairs[int(rng.integers(0, len(pairs)))]))
            else:
                drawn = [keys[int(i)] for i in rng.integers(0, len(keys), cfg.place_batch)]
            img, cls, rank, xy, counts, where = self._tokens(drawn)
            style = torch.tensor([self.data.styles[part] for part, _ in drawn])
            loss = F.mse_loss(self.G.placer(img, cls, rank, counts, style, where), xy)
            self.opt_p.zero_grad()
            loss.backward()
            self.opt_p.step()
        return loss.detach()

    def _fit_packing(self, refit: bool = False) -> None:
        """Fit the arranger's line packing to each style of the data it has no fit for (``refit``:
        to every style of the data, a fit it has replaced), from the pairs of every folder of that
        style, once a run (a style fitted is kept on resume), printing how well each fit holds on
        kept-out pairs."""
        packing = self.G.packing
        if packing is None or self._packing_tried:
            return
        self._packing_tried = True
        by_style: dict[int, list[int]] = {}
        for part, ds in enumerate(self.data.parts):
            if ds.pairs:
                by_style.setdefault(self.data.styles[part], []).append(part)
        for s, parts in by_style.items():
            if bool(packing.fitted[s]) and not refit:
                continue
            ds = self.data.parts[parts[0]]
            first = ds.pair(ds.pairs[0])
            v = ds.views[0]
            K = torch.as_tensor(first["intrinsics"][v], dtype=torch.float64)
            T = torch.as_tensor(first["extrinsics"][1, v], dtype=torch.float64)
            camera = K @ T[:3]
            h, w = first["semantic"].shape[-2:]
            if packing.image_size.any():
                same = (int(packing.image_size[0]), int(packing.image_size[1])) == (w, h)
                if not same or not torch.allclose(packing.camera, camera, atol=1e-4):
                    raise ConfigError(
                        f"{ds.root}: its top camera or image size is not the one the arranger's line packing "
                        "was fitted with; one arranger packs for one camera"
                    )
            keys = [(part, i) for part in parts for i in self.data.parts[part].pairs]
            examples = [self.places[k][:3] for k in keys]
            where = [self.places[k][3] for k in keys]
            fit, report = fit_style(examples, camera, (w, h), PackFit(seed=self.cfg.seed), where=where)
            fit.update(fit_headings(self._tidy_yaws(parts)))
            name = self.G.style_names[s]
            verdict = "left to the placer"
            if report["accepted"]:
                verdict = "packed in anchored lines" if report["anchored"] else "packed"
            taught = [
                f"{OBJECT_NAMES[c]} {math.degrees(fit['heading'][c]):.0f}°"
                for c in range(len(fit["heading"]))
                if fit["heading_known"][c]
            ]
            tqdm.write(
                f"line packing of {name}: {verdict}; {100 * report['share_within']:.1f} % of "
                f"{report['objects']:.0f} kept-out objects within 3 px (median {report['median_px']:.2f} px"
                + (f"; lines alone: {100 * report['lines_share_within']:.1f} %" if report["anchored"] else "")
                + f"); headings: {', '.join(taught) or 'none the examples agree on'}"
            )
            if report["accepted"]:
                packing.camera.copy_(camera)
                packing.image_size.copy_(torch.tensor([w, h]))
                packing.set_style(s, fit)
            else:
                packing.fitted[s] = False  # a refitted style the fit no longer explains

    def _tidy_yaws(self, parts: list[int]) -> list[tuple[int, float]]:
        """(class index, tidy yaw) of every object of the pairs of data folders ``parts``."""
        out = []
        for part in parts:
            ds = self.data.parts[part]
            for i in ds.pairs:
                pair = ds.pair(i)
                tidy = zip(pair["classes"], pair["poses"][1], strict=True)
                out += [(int(c), quat_yaw(p[3:7])) for c, p in tidy if c >= 0]
        return out

    def _placement(self, b: dict[str, torch.Tensor], h: int, w: int) -> torch.Tensor:
        """Placement map of the batch's true places, slightly jittered (the generator's input)."""
        cfg = self.cfg
        assert isinstance(cfg, ArrangeTrainConfig)
        keys = list(zip(b["part"].tolist(), b["pair_index"].tolist(), strict=True))
        img, cls, rank, xy, counts, _ = self._tokens(keys)
        scale = torch.tensor([2 / (w - 1), 2 / (h - 1)])
        jittered = xy + torch.randn_like(xy) * cfg.place_jitter_px * scale
        return placement_planes(img, cls, jittered, len(counts), h, w)

    def train_step(self) -> dict[str, float]:
        cfg = self.cfg
        assert isinstance(cfg, ArrangeTrainConfig)
        self._seed_step()
        self._fit_packing()
        b = self.batch(self.step)
        messy_ids, tidy_ids = b["messy_semantic"], b["tidy_semantic"]
        messy, tidy = one_hot(messy_ids), one_hot(tidy_ids)
        # Mask autoencoder (gives the structure codes).
        rec = torch.zeros(())
        for ids, x in ((messy_ids, messy), (tidy_ids, tidy)):
            s, t = self.E(x)
            rec = rec + F.cross_entropy(self.Dec(s, t), ids)
        self.opt_e.zero_grad()
        rec.backward()
        self.opt_e.step()
        place_loss = self._train_placer()
        # Discriminators.
        places = self._placement(b, *messy_ids.shape[1:])
        cond_in = self.G.inputs(messy_ids, b["style"], places)
        logits = self.G.net(cond_in)
        fake = torch.softmax(logits, 1)
        real_pair, fake_pair = torch.cat([cond_in, tidy], 1), torch.cat([cond_in, fake.detach()], 1)
        d_loss = 0.5 * (multiscale_gan(self.D(real_pair), True) + multiscale_gan(self.D(fake_pair), False))
        with torch.no_grad():
            cond, code_real = self.E(messy)[0], self.E(tidy)[0]
        code_fake = self.E(fake.detach())[0]
        dl_loss = latent_loss_d(self.DL(cond, code_real), self.DL(cond, code_fake.detach()))
        self.opt_d.zero_grad()
        (d_loss + dl_loss).backward()
        self.opt_d.step()
        # Generator.
        d_fake = self.D(torch.cat([cond_in, fake], 1))
        g_gan = multiscale_gan(d_fake, True)
        g_fm = feature_matching(d_fake, self.D(real_pair))
        g_lat = latent_loss_g(self.DL(cond, self.E(fake)[0])) if cfg.lambda_latent > 0 else torch.zeros(())
        g_ce = self._supervised(logits, tidy_ids, b["tidy_instance"])
        g_loss = g_gan + cfg.lambda_fm * g_fm + cfg.lambda_latent * g_lat + cfg.lambda_ce * g_ce
        self.opt_g.zero_grad()
        g_loss.backward()
        self.opt_g.step()
        losses = {"g_gan": g_gan, "g_fm": g_fm, "g_latent": g_lat, "g_ce": g_ce, "place": place_loss}
        losses.update(d=d_loss, d_latent=dl_loss, autoencoder=rec)
        return self.record(losses)

    def _supervised(self, logits: torch.Tensor, tidy_ids: torch.Tensor, tidy_instance: torch.Tensor) -> torch.Tensor:
        """The supervised term: cross-entropy with object pixels weighed up and, with
        ``separation_weight``, the pixels between neighbours of one class weighed up more
        (:func:`separation_weights`), so that a row of small objects is drawn apart, not as one bar."""
        cfg = self.cfg
        assert isinstance(cfg, ArrangeTrainConfig)
        if cfg.separation_weight == 0:
            return F.cross_entropy(logits, tidy_ids, weight=self.ce_weight)
        per_class = self.ce_weight[tidy_ids]
        between = separation_weights(tidy_instance, tidy_ids, cfg.separation_sigma_px)
        ce = F.cross_entropy(logits, tidy_ids, reduction="none")
        return (ce * per_class * (1 + cfg.separation_weight * between)).sum() / per_class.sum()


def _expand(w: torch.Tensor, dim: int, at: int, old: list[str], new: list[str], learned: set[str]) -> torch.Tensor:
    """``w`` with the style slices (along ``dim``, from ``at``) of styles ``old`` rearranged for
    ``new``: a ``learned`` style keeps its slice, any other gets the learned ones' mean."""
    parts = w.split([at, len(old), w.shape[dim] - at - len(old)], dim)
    slices = {n: parts[1].narrow(dim, old.index(n), 1) for n in old if n in learned}
    mean = torch.cat(list(slices.values()), dim).mean(dim, keepdim=True)
    return torch.cat([parts[0], *[slices.get(n, mean) for n in new], parts[2]], dim)
