"""What every goal-imagination training stage shares: data from one or more dataset folders, batches
drawn from ``(seed, step)``, atomic checkpoints with exact resume, a tqdm bar and loss curves (PNG).

A stage subclasses :class:`StageTrainer`: it names its networks and optimisers, builds them in
:meth:`StageTrainer.build` and does one optimisation step in :meth:`StageTrainer.train_step`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from fetch_tidy import checks
from fetch_tidy.atomic import atomic_path, write_json, write_torch
from fetch_tidy.data.dataset import PairDataset
from fetch_tidy.errors import ConfigError, WeightsError
from fetch_tidy.imagine.checkpoints import CHECKPOINT, read_checkpoint
from fetch_tidy.imagine.networks.tensors import style_index

#: The camera the goal-imagination models see by default: the fixed camera above the robot,
#: looking down over the table (every object in view, few occlusions).
DEFAULT_VIEW = "top"


@dataclass(frozen=True)
class TrainConfig:
    """Settings every stage has (recorded in the checkpoint; a resume must match them, except
    ``steps`` and ``checkpoint_every``, so a run can be extended)."""

    steps: int = 3000
    batch: int = 8
    lr: float = 2e-4
    view: str = DEFAULT_VIEW
    seed: int = 0
    checkpoint_every: int = 250
    #: A weights file whose network the run starts from (fine-tuning; ``train --resume-from``).
    init_from: str | None = None
    #: Draw each example from a dataset folder picked uniformly, then a pair in it (a few hundred
    #: pairs of a new style beside large sets of the old ones); False: every pair alike.
    balance_parts: bool = False

    def __post_init__(self) -> None:
        for name in ("steps", "batch", "checkpoint_every"):
            object.__setattr__(self, name, checks.integer(name, getattr(self, name), 1))
        object.__setattr__(self, "lr", checks.real("lr", self.lr, hi=1.0, positive=True))
        object.__setattr__(self, "seed", checks.integer("seed", self.seed, 0))


class StyledPairs:
    """The pairs of one split of several dataset folders, each with its tidy style (from its manifest).

    Item ``k`` is the :class:`PairDataset` item plus ``style`` (int index into the
    registered styles, :data:`~fetch_tidy.scene.tidy.STYLES`)
    and ``part`` (which folder it came from).
    """

    def __init__(
        self, roots: Sequence[str | Path], split: str, view: str, keys: tuple[str, ...] = ("rgb", "semantic")
    ) -> None:
        if not roots:
            raise ConfigError("no dataset folder given (--data DIR [DIR ...])")
        self.parts = [PairDataset(r, split, views=(view,)) for r in roots]
        for p in self.parts:
            p.preload(keys)
        self.styles = [style_index(p.tidy_style) for p in self.parts]
        self.offsets = np.cumsum([0] + [len(p) for p in self.parts])
        if self.offsets[-1] == 0:
            raise ConfigError(f"the {split} split of {list(map(str, roots))} is empty")

    def __len__(self) -> int:
        return int(self.offsets[-1])

    def draw(self, rng: np.random.Generator, n: int, balanced: bool = False) -> np.ndarray:
        """``n`` item indices: uniform over every item, or (``balanced``) over the folders first."""
        if not balanced:
            return rng.integers(0, len(self), n)
        sizes = np.diff(self.offsets)
        part = rng.choice(np.flatnonzero(sizes), n)
        return self.offsets[part] + (rng.random(n) * sizes[part]).astype(np.int64)

    def __getitem__(self, k: int) -> dict[str, Any]:
        part = int(np.searchsorted(self.offsets, k, side="right") - 1)
        item = self.parts[part][k - int(self.offsets[part])]
        item["style"] = self.styles[part]
        item["part"] = part
        return item


def collate(items: Sequence[dict[str, Any]]) -> dict[str, torch.Tensor]:
    """Stack dataset items into a batch (ints become tensors)."""
    return {
        k: torch.stack([it[k] for it in items])
        if torch.is_tensor(items[0][k])
        else torch.tensor([it[k] for it in items])
        for k in items[0]
    }


class StageTrainer:
    """Trains one stage in ``out`` (resuming from its checkpoint when one exists).

    Subclasses set :attr:`stage`, :attr:`nets` (attribute names of the networks),
    :attr:`opts` (of the optimisers) and :attr:`curves` (loss keys to plot), and implement
    :meth:`build` and :meth:`train_step`.
    """

    stage: ClassVar[str] = ""
    config_class: ClassVar[type[TrainConfig]] = TrainConfig
    nets: ClassVar[tuple[str, ...]] = ()
    opts: ClassVar[tuple[str, ...]] = ()
    curves: ClassVar[tuple[str, ...]] = ()
    #: The network that inference uses (exported as the stage's weights) and its kind (see
    #: :data:`fetch_tidy.imagine.networks.models.NETWORKS`).
    inference_net: ClassVar[str] = ""
    model_kind: ClassVar[str] = ""
    #: The arrays of each pair the stage reads (kept in memory).
    data_keys: ClassVar[tuple[str, ...]] = ("rgb", "semantic")
    #: The shipped weights file of the network it trains (``--resume-from shipped``; default ``<stage>.pt``).
    shipped_file: ClassVar[str] = ""
    #: Whether the networks it starts from (``--resume-from``) keep every style they learned (a stage
    #: that trains no weights of theirs): its file then lists the styles of both.
    keeps_learned_styles: ClassVar[bool] = False

    def __init__(self, data: str | Path | Sequence[str | Path], out: str | Path, cfg: TrainConfig) -> None:
        if not isinstance(cfg, self.config_class):
            raise ConfigError(f"stage {self.stage} takes a {self.config_class.__name__}, not {type(cfg).__name__}")
        self.cfg = cfg
        self.out = Path(out)
        roots = [data] if isinstance(data, str | Path) else list(data)
        self.data = StyledPairs(roots, "train", cfg.view, self.data_keys)
        if cfg.batch > len(self.data):
            raise ConfigError(
                f"batch={cfg.batch}: the training split holds {len(self.data)} examples; give --batch "
                f"{len(self.data)} or less (or more pairs)"
            )
        self.data_roots = [str(r) for r in roots]
        torch.manual_seed(cfg.seed)
        self.build()
        self.step = 0
        self.seconds = 0.0  # training wall time so far, over every resume
        self.log: list[dict[str, float]] = []
        if (self.out / CHECKPOINT).exists():
            self._load()
        elif cfg.init_from:
            self._init_from(Path(cfg.init_from))

    def _init_from(self, path: Path) -> None:
        """Start the inference network from a weights file of this stage's kind (:meth:`adapt`
        fits it to this run's network; what this network adds keeps its fresh start)."""
        from fetch_tidy.imagine.weights import load_weights

        if not path.exists():
            raise ConfigError(f"--resume-from {path}: no such weights file")
        source, payload = load_weights(path)  # checked as any weights file is
        if payload.get("kind") != self.model_kind:
            raise ConfigError(
                f"--resume-from {path}: not a {self.model_kind} weights file (fetch-tidy export writes them)"
            )
        state = source.state_dict()
        net = self.inference_module()
        state = self.adapt(state, payload)
        missing, unexpected = net.load_state_dict(state, strict=False)
        allowed = self.new_parameters(payload)
        bad = [k for k in missing if not any(k.startswith(a) for a in allowed)]
        if unexpected or bad:
            raise ConfigError(
                f"--resume-from {path}: its network does not fit this run's (missing {bad[:3]}, "
                f"unexpected {unexpected[:3]}); train with the settings it was made with"
            )

    def adapt(self, state: dict[str, torch.Tensor], payload: dict[str, Any]) -> dict[str, torch.Tensor]:
        """A weights file's state fitted to this run's network (default: as it is)."""
        return state

    def new_parameters(self, payload: dict[str, Any]) -> tuple[str, ...]:
        """Prefixes of parameters this run's network may have beyond a weights file's (default: none)."""
        return ()

    # ----------------------------------------------------------- to override
    def build(self) -> None:
        """Create the networks and optimisers named in :attr:`nets` and :attr:`opts`."""
        raise NotImplementedError

    def train_step(self) -> dict[str, float]:
        """One optimisation step of every network on :meth:`batch`; returns the step's losses."""
        raise NotImplementedError

    @staticmethod
    def model_kwargs(cfg: Any) -> dict[str, Any]:
        """Settings (from the training config) that rebuild the inference network."""
        raise NotImplementedError

    # --------------------------------------------------------------- helpers
    @staticmethod
    def adam(params: Any, lr: float) -> torch.optim.Adam:
        """Adam with the GAN betas of pix2pix / pix2pixHD."""
        return torch.optim.Adam(params, lr=lr, betas=(0.5, 0.999))

    def batch(self, step: int, stream: int = 0) -> dict[str, torch.Tensor]:
        """The batch of ``step`` (stream ``k`` gives an independent draw, e.g. unpaired samples)."""
        rng = np.random.default_rng([self.cfg.seed, step, stream])
        idx = self.data.draw(rng, self.cfg.batch, self.cfg.balance_parts)
        return collate([self.data[int(i)] for i in idx])

    def _seed_step(self) -> None:
        torch.manual_seed(self.cfg.seed * 1_000_003 + self.step)

    def record(self, losses: dict[str, torch.Tensor]) -> dict[str, float]:
        """Advance the step counter and log the step's losses."""
        self.step += 1
        row = {"step": float(self.step), **{k: float(v.detach()) for k, v in losses.items()}}
        self.log.append(row)
        return row

    # ------------------------------------------------------------ checkpoints
    def _state(self) -> dict[str, Any]:
        return {
            "stage": self.stage,
            "config": dataclasses.asdict(self.cfg),
            "data": self.data_roots,
            "data_resolved": [str(Path(r).resolve()) for r in self.data_roots],
            "step": self.step,
            "seconds": self.seconds,
            "nets": {k: getattr(self, k).state_dict() for k in self.nets},
            "opts": {k: getattr(self, k).state_dict() for k in self.opts},
            "log": self.log,
        }

    def save(self) -> Path:
        """Write the checkpoint atomically (temporary file, then rename), the loss log and its plot."""
        self.out.mkdir(parents=True, exist_ok=True)
        path = self.out / CHECKPOINT
        write_torch(path, self._state())
        write_json(self.out / "losses.json", self.log, indent=None)
        plot_losses(self.log, self.curves, self.out / "losses.png", self.stage)
        return path

    def _load(self) -> None:
        path = self.out / CHECKPOINT
        try:
            state = read_checkpoint(path)
        except WeightsError as exc:
            raise WeightsError(
                f"{exc}. It is this run's checkpoint: delete it to train the run from the start"
            ) from None
        if state.get("stage", self.stage) != self.stage:
            raise ConfigError(f"checkpoint {path} is of stage {state.get('stage')!r}, not {self.stage!r}")
        if _fixed(state.get("config") or {}) != _fixed(dataclasses.asdict(self.cfg)):
            raise ConfigError(f"checkpoint {path} was made with other settings: {state.get('config')}")
        for k, sd in state["nets"].items():
            getattr(self, k).load_state_dict(sd)
        for k, sd in state["opts"].items():
            getattr(self, k).load_state_dict(sd)
        self.step = int(state["step"])
        self.seconds = float(state.get("seconds") or 0.0)
        self.log = list(state["log"])

    def train(self, progress: bool = True) -> None:
        """Train to ``cfg.steps``, checkpointing every ``cfg.checkpoint_every`` steps and at the end.

        Denormal floats are flushed to zero: as GAN weights shrink, denormal arithmetic made CPU
        steps up to 1.6x slower.
        """
        torch.set_flush_denormal(True)
        bar = tqdm(total=self.cfg.steps, initial=self.step, desc=self.stage, disable=not progress)
        while self.step < self.cfg.steps:
            t0 = time.perf_counter()
            row = self.train_step()
            self.seconds += time.perf_counter() - t0
            bar.update(1)
            main = self.curves[0] if self.curves else next(iter(row))
            bar.set_postfix({main: f"{row[main]:.3f}"})
            if self.step % self.cfg.checkpoint_every == 0:
                self.save()
        bar.close()
        self.save()

    def inference_module(self) -> nn.Module:
        """The trained network inference uses."""
        return getattr(self, self.inference_net)


def _fixed(cfg: dict[str, Any]) -> dict[str, Any]:
    """The settings a resumed run must share (the step budget and checkpoint interval may change)."""
    return {k: v for k, v in cfg.items() if k not in ("steps", "checkpoint_every")}


class SingleNetTrainer(StageTrainer):
    """A stage that trains one network, ``net`` (a :attr:`network` of the config's ``ngf`` and
    ``depth``), with one Adam optimiser, ``opt``, at the config's ``lr``."""

    nets = ("net",)
    opts = ("opt",)
    inference_net = "net"
    network: ClassVar[type[torch.nn.Module]] = torch.nn.Module

    @staticmethod
    def model_kwargs(cfg: Any) -> dict[str, Any]:
        return {"ngf": cfg.ngf, "depth": cfg.depth}

    def build(self) -> None:
        self.net = self.network(**self.model_kwargs(self.cfg))
        self.opt = torch.optim.Adam(self.net.parameters(), lr=self.cfg.lr)


def plot_losses(log: list[dict[str, float]], keys: Sequence[str], path: Path, title: str) -> None:
    """Loss curves of a run (PNG), smoothed over a window of 1 % of the steps."""
    if not log:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([r["step"] for r in log])
    fig, ax = plt.subplots(figsize=(7, 4))
    k = max(1, len(log) // 100)
    for key in keys or [k for k in log[0] if k != "step"]:
        v = np.array([r[key] for r in log])
        smooth = np.convolve(v, np.ones(k) / k, mode="valid")
        ax.plot(steps[k - 1 :], np.maximum(smooth, 1e-6), label=key)
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("loss")
    ax.set_title(f"{title} training")
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
