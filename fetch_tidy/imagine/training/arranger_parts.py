"""The arranger's parts trained alone, each from an arranger's weights (``--resume-from``): its
placer (``fetch-tidy train place``) or its line packing (``fetch-tidy train pack``); the rest of
the arranger is kept as it is."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.networks.arranger import Arranger
from fetch_tidy.imagine.training.arrange import ArrangeTrainConfig, ArrangeTrainer


@dataclass(frozen=True)
class PlaceTrainConfig(ArrangeTrainConfig):
    """Placer-only settings: the placer's updates a step (the generator is left as it is), and a
    run as long as the rate's decay: a placer keeps learning where objects go precisely while the
    rate falls (on ``in_place`` val its median error went from 2.1 px at step 200 to 1.2 px at
    step 1000 of such a run)."""

    steps: int = 1000
    place_updates: int = 8
    place_decay_steps: int = 1000


class PlaceTrainer(ArrangeTrainer):
    """Trains only the placer of an arranger (``--resume-from`` an arranger's weights; the generator,
    which draws the tidy mask around given places, is kept as it is). Where objects go is learned
    from tokens alone, so many more placer updates fit in a minute than arranger steps: what a
    style whose layout is harder to place (``in_place``) needs."""

    stage = "place"
    shipped_file = "arrange.pt"  # it trains the shipped arranger's placer
    config_class = PlaceTrainConfig
    nets = ("G",)
    opts = ("opt_p",)
    curves = ("place",)

    def build(self) -> None:
        cfg = self.cfg
        assert isinstance(cfg, PlaceTrainConfig)
        self.G = Arranger(**self.model_kwargs(cfg))
        self.opt_p = torch.optim.Adam(self.G.placer.parameters(), lr=cfg.place_lr)
        self.places = self._pair_objects()
        self.place_keys = sorted(self.places)

    def train_step(self) -> dict[str, float]:
        self._seed_step()
        self._fit_packing()
        return self.record({"place": self._train_placer()})


@dataclass(frozen=True)
class PackTrainConfig(ArrangeTrainConfig):
    """Packing-only settings: one step, which fits the line packing of each style of the data."""

    steps: int = 1
    packing: bool = True


class PackTrainer(ArrangeTrainer):
    """Fits only the line packing of an arranger (``--resume-from`` an arranger's weights; its
    placer and generator are kept as they are): the numbers of each line style of the data,
    learned from its example pairs in about a minute a style; a style the file had fitted is
    fitted again (the file's other styles are kept)."""

    stage = "pack"
    shipped_file = "arrange.pt"
    keeps_learned_styles = True
    config_class = PackTrainConfig
    nets = ("G",)
    opts = ()
    curves = ("packed",)

    def build(self) -> None:
        cfg = self.cfg
        assert isinstance(cfg, PackTrainConfig)
        if not cfg.packing:
            raise ConfigError("the pack stage fits the line packing: it cannot run without it")
        self.G = Arranger(**self.model_kwargs(cfg))
        self.places = self._pair_objects()
        self.place_keys = sorted(self.places)

    def train_step(self) -> dict[str, float]:
        self._fit_packing(refit=True)
        assert self.G.packing is not None
        return self.record({"packed": self.G.packing.fitted.sum().float()})
