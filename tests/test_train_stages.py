"""Training every goal-imagination stage and baseline: it learns, resumes exactly, refuses bad checkpoints."""

from __future__ import annotations

import pytest
import torch

from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.training.export import export_weights
from fetch_tidy.imagine.training.stages import STAGES, trainer_class
from fetch_tidy.imagine.training.trainer import CHECKPOINT
from fetch_tidy.imagine.weights import load_weights

#: Tiny widths per stage, so a run takes seconds.
TINY = {
    "segment": {"ngf": 4},
    "instances": {"ngf": 4},
    "arrange": {"ngf": 4, "ndf": 4},
    "place": {"ngf": 4, "place_batch": 16},
    "pack": {"ngf": 4},
    "texture": {"ch": 16, "patch": 8, "n_refs": 2},
    "pix2pix": {"ngf": 4},
    "cyclegan": {"ngf": 4},
    "keypoints": {"ngf": 4},
}


def _trainer(stage, data, out, **kw):
    cls = trainer_class(stage)
    base = {"steps": 4, "batch": 2, "view": "top", "checkpoint_every": 2, "lr": 2e-3, **TINY[stage]}
    return cls(data, out, cls.config_class(**{**base, **kw}))


@pytest.mark.parametrize("stage", [s for s in STAGES.names() if s != "pack"])  # pack fits, no loss
def test_a_short_run_lowers_the_stage_loss(stage, tiny_pairs, tmp_path):
    t = _trainer(stage, tiny_pairs, tmp_path / "run", steps=30)
    t.train(progress=False)
    main = [r[t.curves[0]] for r in t.log]
    assert sum(main[-5:]) / 5 < sum(main[:5]) / 5, main
    assert (tmp_path / "run" / "losses.png").stat().st_size > 1000
    assert t.seconds > 0


def test_a_run_resumed_from_weights_starts_from_them_and_adapts_to_a_new_style(tiny_pairs, tmp_path):
    from fetch_tidy.imagine.training.export import export_weights
    from fetch_tidy.scene.catalog import NUM_SEG_CLASSES

    rows, columns = tiny_pairs
    _trainer("arrange", [rows], tmp_path / "base", steps=4).train(progress=False)
    export_weights(tmp_path / "base", tmp_path / "base.pt")
    base, meta = load_weights(tmp_path / "base.pt", "arranger")
    assert meta["styles"] == ["rows"]
    t = _trainer("arrange", [columns], tmp_path / "adapt", steps=30, lr=1e-3, init_from=str(tmp_path / "base.pt"))
    key = "net.features.1.weight"
    w0, w1 = base.state_dict()[key], t.G.state_dict()[key]
    c = NUM_SEG_CLASSES
    torch.testing.assert_close(w1[:, :c], w0[:, :c])  # the mask inputs as learned
    torch.testing.assert_close(w1[:, c + 1], w0[:, c])  # columns, never learned: the learned styles' mean
    torch.testing.assert_close(t.G.placer.cls.weight, base.placer.cls.weight)
    t.train(progress=False)
    ce = [r["g_ce"] for r in t.log]
    assert sum(ce[-5:]) / 5 < sum(ce[:5]) / 5, ce  # the new style's examples lower its loss
    # A fresh placer: the generator from the file, the placer (with a line order) learns anew.
    fresh = _trainer(
        "arrange",
        [columns],
        tmp_path / "fresh",
        init_from=str(tmp_path / "base.pt"),
        fresh_placer=True,
        line_order=True,
    )
    torch.testing.assert_close(fresh.G.state_dict()[key][:, :c], w0[:, :c])
    assert not torch.allclose(fresh.G.placer.cls.weight, base.placer.cls.weight)
    assert fresh.G.placer.line_order and not fresh.G.placer.key.weight.any()  # no order yet
    with pytest.raises(ConfigError, match="not a texture weights file"):
        _trainer("texture", [rows], tmp_path / "tex", init_from=str(tmp_path / "base.pt"))
    with pytest.raises(ConfigError, match="no such weights file"):
        _trainer("arrange", [rows], tmp_path / "none", init_from=str(tmp_path / "missing.pt"))


def test_the_pack_stage_fits_a_line_packing_and_keeps_the_rest(tiny_pairs, tmp_path):
    rows, columns = tiny_pairs
    _trainer("arrange", [rows, columns], tmp_path / "base", steps=2).train(progress=False)
    export_weights(tmp_path / "base", tmp_path / "base.pt")
    base, base_meta = load_weights(tmp_path / "base.pt", "arranger")
    t = _trainer("pack", [rows, columns], tmp_path / "pack", steps=1, init_from=str(tmp_path / "base.pt"))
    t.train(progress=False)
    # Ten tiny pairs a style: columns' fit holds on its kept-out pairs, rows' (three objects) does not.
    assert t.G.packing is not None and t.G.packing.fitted.tolist() == [False, True, False, False]
    assert t.log[-1]["packed"] == 1.0
    # The placer and generator as the run started them from the file (a style it never learned
    # starts as the learned ones' mean), unchanged by the step.
    for name, v in t.adapt(base.state_dict(), base_meta).items():
        torch.testing.assert_close(t.G.state_dict()[name], v)
    export_weights(tmp_path / "pack", tmp_path / "packed.pt")
    packed, meta = load_weights(tmp_path / "packed.pt", "arranger")
    assert meta["started_from"]["file"] == "base.pt" and meta["started_from"]["steps"] == 2
    torch.testing.assert_close(packed.packing.spacing, t.G.packing.spacing)  # the fitted numbers, not rounded
    # A pack run on one style keeps the file's others: its file still lists every style it learned.
    _trainer("pack", [columns], tmp_path / "pack_one", steps=1, init_from=str(tmp_path / "base.pt")).train(
        progress=False
    )
    export_weights(tmp_path / "pack_one", tmp_path / "one.pt")
    assert load_weights(tmp_path / "one.pt", "arranger")[1]["styles"] == ["rows", "columns"]
    # An arrange run from the packed file keeps the fitted styles' numbers and fits none anew.
    again = _trainer(
        "arrange", [rows], tmp_path / "again", steps=1, packing=True, init_from=str(tmp_path / "packed.pt")
    )
    torch.testing.assert_close(again.G.packing.key, t.G.packing.key)
    with pytest.raises(ConfigError, match="cannot run without it"):
        _trainer("pack", [rows], tmp_path / "off", packing=False)


@pytest.mark.parametrize("stage", ["arrange", "texture"])
def test_a_resumed_run_ends_exactly_where_an_uninterrupted_one_does(stage, tiny_pairs, tmp_path):
    whole = _trainer(stage, tiny_pairs, tmp_path / "whole")
    whole.train(progress=False)
    half = _trainer(stage, tiny_pairs, tmp_path / "half", steps=2)
    half.train(progress=False)
    resumed = _trainer(stage, tiny_pairs, tmp_path / "half", steps=4)  # a larger budget extends the run
    assert resumed.step == 2
    resumed.train(progress=False)
    for a, b in zip(whole.G.state_dict().values(), resumed.G.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b)


def test_bad_checkpoints_are_refused(tiny_pairs, tmp_path):
    run = tmp_path / "run"
    _trainer("arrange", tiny_pairs, run, steps=2).train(progress=False)
    with pytest.raises(ConfigError, match="other settings"):
        _trainer("arrange", tiny_pairs, run, steps=2, lambda_latent=0.0)
    with pytest.raises(ConfigError, match="stage 'arrange', not 'segment'"):
        _trainer("segment", tiny_pairs, run, steps=2)
    (run / CHECKPOINT).write_bytes(b"not a checkpoint")
    with pytest.raises(ConfigError, match="cannot be read"):
        _trainer("arrange", tiny_pairs, run, steps=2)


def test_exported_weights_rebuild_the_trained_network(tiny_pairs, tmp_path):
    t = _trainer("segment", tiny_pairs, tmp_path / "run", steps=2)
    t.train(progress=False)
    path = export_weights(tmp_path / "run", tmp_path / "segment.pt")
    net, meta = load_weights(path, "segmenter")
    assert meta["size"] == [48, 32] and meta["styles"] == ["rows", "columns"] and meta["steps"] == 2
    assert meta["object_area_px"] and all(a > 0 for a in meta["object_area_px"].values())
    x = torch.rand(1, 3, 32, 48)
    with torch.no_grad():
        torch.testing.assert_close(net(x), t.net.eval()(x), atol=0.05, rtol=0.05)  # float16 storage
    with pytest.raises(ConfigError, match="holds a segmenter"):
        load_weights(path, "arranger")
    with pytest.raises(ConfigError, match="does not exist"):
        load_weights(tmp_path / "missing.pt")
    (tmp_path / "bad.pt").write_bytes(b"\x00" * 10)
    with pytest.raises(ConfigError, match="cannot be read"):
        load_weights(tmp_path / "bad.pt")
    with pytest.raises(ConfigError, match="no training checkpoint"):
        export_weights(tmp_path / "nowhere", tmp_path / "x.pt")


def test_unknown_stages_and_settings_are_refused():
    with pytest.raises(ConfigError, match="allowed: segment, instances, arrange"):
        trainer_class("gan")
    with pytest.raises(ConfigError, match="steps=0; allowed: a whole number >= 1"):
        trainer_class("segment").config_class(steps=0)
    with pytest.raises(ConfigError, match="lr=nan"):
        trainer_class("segment").config_class(lr=float("nan"))


def test_the_structural_loss_changes_the_arrangement_generators_update(tiny_pairs, tmp_path):
    with_latent = _trainer("arrange", tiny_pairs, tmp_path / "a", steps=1)
    without = _trainer("arrange", tiny_pairs, tmp_path / "b", steps=1, lambda_latent=0.0)
    with_latent.train_step()
    without.train_step()
    assert with_latent.log[0]["g_latent"] > 0 and without.log[0]["g_latent"] == 0
    # Same seed, same batch, same discriminator steps: only the generator's objective differs.
    for a, b in zip(with_latent.E.state_dict().values(), without.E.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b)
    differ = [not torch.allclose(a, b) for a, b in zip(with_latent.G.parameters(), without.G.parameters(), strict=True)]
    assert any(differ)


def test_balanced_draws_take_each_folder_equally_often():
    import numpy as np

    from fetch_tidy.imagine.training.trainer import StyledPairs

    pairs = StyledPairs.__new__(StyledPairs)  # a small folder of 10 items beside one of 990
    pairs.offsets = np.array([0, 10, 1000])
    rng = np.random.default_rng(0)
    small = (pairs.draw(rng, 4000, balanced=True) < 10).mean()
    assert 0.45 < small < 0.55
    assert (pairs.draw(rng, 4000) < 10).mean() < 0.03
    drawn = pairs.draw(rng, 4000, balanced=True)
    assert drawn.min() >= 0 and drawn.max() < 1000


def _two_boxes_and_one():
    """A table (24 x 32 px) with two boxes of one class 2 px apart and a box of another class."""
    from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT

    semantic = torch.full((1, 24, 32), 1, dtype=torch.long)  # table
    instance = torch.ones(1, 24, 32, dtype=torch.long)
    cls = SEG_FIRST_OBJECT + 2
    for k, (lo, hi) in enumerate([(4, 10), (12, 18)]):
        semantic[0, 8:16, lo:hi] = cls
        instance[0, 8:16, lo:hi] = SEG_FIRST_OBJECT + k
    semantic[0, 8:16, 24:30] = cls + 1
    instance[0, 8:16, 24:30] = SEG_FIRST_OBJECT + 2
    return semantic, instance, cls


def test_the_separation_weight_falls_on_the_gap_between_two_objects_of_one_class():
    from fetch_tidy.imagine.training.losses import separation_weights

    semantic, instance, _ = _two_boxes_and_one()
    w = separation_weights(instance, semantic, sigma=3.0)[0]
    assert w[12, 10:12].min() > 0.5  # the gap between the two (1 + 2 px from them: exp(-9 / 18))
    assert w[12, 4] < 0.2 and w[2, 11] < 0.2  # an outer edge; the table far off the gap
    assert w[:, 24:].max() < 1e-6  # the lone box has no neighbour of its class


def test_the_separation_weight_leaves_the_loss_unchanged_at_zero_and_weighs_a_merged_row(tiny_pairs, tmp_path):
    from torch.nn import functional as F

    from fetch_tidy.scene.catalog import NUM_SEG_CLASSES

    semantic, instance, cls = _two_boxes_and_one()
    plain = _trainer("arrange", tiny_pairs, tmp_path / "plain")
    heavy = _trainer("arrange", tiny_pairs, tmp_path / "heavy", separation_weight=10.0)
    right = F.one_hot(semantic, NUM_SEG_CLASSES).permute(0, 3, 1, 2).float() * 20
    merged, wide = right.clone(), right.clone()
    merged[0, cls, 8:16, 10:12] = 40  # the gap drawn as the class: one bar
    wide[0, cls + 1, 8:16, 30:32] = 40  # as many pixels wrong beside the lone box
    assert torch.allclose(
        plain._supervised(merged, semantic, instance), F.cross_entropy(merged, semantic, weight=plain.ce_weight)
    )
    gain = heavy._supervised(merged, semantic, instance) / plain._supervised(merged, semantic, instance)
    assert gain > 5  # the merge costs far more with the weight
    assert heavy._supervised(wide, semantic, instance) == pytest.approx(
        float(plain._supervised(wide, semantic, instance))
    )
    heavy.train_step()  # the batch's instance masks reach the loss
    assert heavy.log[-1]["g_ce"] > 0
    with pytest.raises(ConfigError):
        _trainer("arrange", tiny_pairs, tmp_path / "bad", separation_weight=-1.0)
