"""Training the arrangement stage: it learns, resumes exactly, and refuses bad checkpoints."""

from __future__ import annotations

import functools

import pytest
import torch

from fetch_tidy.data.generate import GenerateConfig, generate
from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.train_arrange import CHECKPOINT, ArrangeTrainConfig, ArrangeTrainer

SETTINGS = {"object_set": "proxy", "min_objects": 2, "max_objects": 4, "control": "joint", "arm_start": "tucked"}


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    out = tmp_path_factory.mktemp("arrange") / "ds"
    cfg = GenerateConfig(pairs=10, views=("top",), size=(48, 32), seed=1, shard_size=5)
    generate(out, cfg, functools.partial(FetchTidyEnv, **SETTINGS), SETTINGS, progress=False)
    return out


def _cfg(**kw):
    base = {"steps": 4, "batch": 2, "ngf": 4, "ndf": 4, "view": "top", "checkpoint_every": 2, "lr": 1e-3}
    return ArrangeTrainConfig(**{**base, **kw})


def test_training_lowers_the_supervised_loss(data, tmp_path):
    t = ArrangeTrainer(data, tmp_path / "run", _cfg(steps=12))
    t.train(progress=False)
    ce = [r["g_ce"] for r in t.log]
    assert ce[-1] < ce[0]
    assert (tmp_path / "run" / "losses.png").stat().st_size > 1000


def test_a_resumed_run_ends_exactly_where_an_uninterrupted_one_does(data, tmp_path):
    whole = ArrangeTrainer(data, tmp_path / "whole", _cfg())
    whole.train(progress=False)
    half = ArrangeTrainer(data, tmp_path / "half", _cfg(steps=2))
    half.train(progress=False)
    resumed = ArrangeTrainer(data, tmp_path / "half", _cfg(steps=4))
    assert resumed.step == 2
    # A larger step budget extends the run.
    resumed.train(progress=False)
    for a, b in zip(whole.G.state_dict().values(), resumed.G.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b)


def test_bad_checkpoints_are_refused(data, tmp_path):
    run = tmp_path / "run"
    ArrangeTrainer(data, run, _cfg(steps=2)).train(progress=False)
    with pytest.raises(ConfigError, match="other settings"):
        ArrangeTrainer(data, run, _cfg(steps=2, lambda_latent=0.0))
    (run / CHECKPOINT).write_bytes(b"not a checkpoint")
    with pytest.raises(ConfigError, match="cannot be read"):
        ArrangeTrainer(data, run, _cfg(steps=2))
