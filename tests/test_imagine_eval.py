"""Goal imagination at inference and its evaluation: counting, metrics, the imaginers, the evaluate command."""

from __future__ import annotations

import json
from collections import Counter

import numpy as np
import pytest
import torch
from conftest import _tiny_dataset

from fetch_tidy.counting import count_objects
from fetch_tidy.errors import ConfigError, UnknownNameError
from fetch_tidy.imagine.evaluation.metrics import centroid_errors, confusion, miou, object_areas, psnr, ssim
from fetch_tidy.imagine.rule_based import RuleImaginer, names_of
from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT, SEG_TABLE
from fetch_tidy.scene.tidy import ARRANGEMENTS

A, B = SEG_FIRST_OBJECT, SEG_FIRST_OBJECT + 1


def _scene() -> np.ndarray:
    m = np.full((32, 48), SEG_TABLE, np.uint8)
    m[2:8, 2:8] = A  # 36 px
    m[2:8, 20:26] = A
    m[20:26, 10:22] = B  # two B objects of 36 px touching: one component of 72 px
    return m


def test_objects_are_counted_by_class_and_merged_neighbours_split_by_area():
    m = _scene()
    assert count_objects(m) == Counter({A: 2, B: 1})
    assert count_objects(m, {A: 36.0, B: 36.0}) == Counter({A: 2, B: 2})
    m[30, 40] = A  # a one-pixel speck is not an object
    assert count_objects(m)[A] == 2


def test_typical_areas_come_from_instance_masks():
    inst = np.zeros((10, 10), np.uint8)
    inst[0:3, 0:4] = SEG_FIRST_OBJECT  # slot 0: 12 px
    inst[5:9, 5:9] = SEG_FIRST_OBJECT + 1  # slot 1: 16 px
    areas = object_areas([inst, inst], [np.array([2, 5, -1]), np.array([2, 5, -1])])
    assert areas == {SEG_FIRST_OBJECT + 2: 12.0, SEG_FIRST_OBJECT + 5: 16.0}


def test_mask_and_image_metrics():
    m = _scene()
    assert miou(confusion(m, m)) == 1.0
    shifted = np.roll(m, 3, axis=1)
    assert 0 < miou(confusion(shifted, m)) < 1
    assert centroid_errors(m, m) == [0.0, 0.0, 0.0]
    assert sorted(centroid_errors(shifted, m)) == pytest.approx([3.0, 3.0, 3.0])
    img = torch.rand(2, 3, 32, 48)
    assert ssim(img, img).tolist() == pytest.approx([1.0, 1.0])
    noisy = (img + 0.1 * torch.randn_like(img)).clamp(0, 1)
    assert (ssim(noisy, img) < 0.99).all()
    assert psnr(noisy, img).mean() == pytest.approx(20.0, abs=1.5)  # sigma 0.1 noise -> about 20 dB


def test_the_rule_based_imaginer_draws_the_counted_objects(tmp_path):
    from fetch_tidy.imagine.networks.segmenter import Segmenter

    assert names_of(Counter({B: 2, A: 1}), 8) == [OBJECT_NAMES[0], OBJECT_NAMES[1], OBJECT_NAMES[1]]
    assert len(names_of(Counter({A: 10}), 8)) == 8
    calls = []

    def draw(names, style):
        calls.append((names, style))
        return np.full((32, 48), A, np.uint8), np.zeros((32, 48, 3), np.uint8)

    _write_weights(tmp_path, "segment.pt", "segmenter", Segmenter(ngf=4), {"ngf": 4})
    rule = RuleImaginer(draw, weights=tmp_path, style="columns", counter="components")
    torch.manual_seed(0)
    goal = rule.imagine(np.zeros((2, 32, 48, 3), np.uint8))
    assert goal.tidy_mask.shape == (2, 32, 48) and goal.tidy_rgb.shape == (2, 32, 48, 3)
    assert all(style == "columns" for _, style in calls)


def _write_weights(folder, name, kind, net, kwargs):
    from fetch_tidy.imagine.weights import FORMAT

    torch.save(
        {"format": FORMAT, "kind": kind, "kwargs": kwargs, "state_dict": net.state_dict(), "size": [48, 32]},
        folder / name,
    )


def test_imaginer_input_is_checked(tmp_path):
    from fetch_tidy.imagine.arranging import ArrangingImaginer
    from fetch_tidy.imagine.imaginers import ImaginerRequest, make_imaginer
    from fetch_tidy.imagine.networks.arranger import Arranger
    from fetch_tidy.imagine.networks.segmenter import Segmenter
    from fetch_tidy.imagine.networks.texture import TextureRestorer
    from fetch_tidy.imagine.translating import TranslatingImaginer

    _write_weights(tmp_path, "segment.pt", "segmenter", Segmenter(ngf=4), {"ngf": 4})
    _write_weights(tmp_path, "arrange.pt", "arranger", Arranger(ngf=4), {"ngf": 4, "style_names": list(ARRANGEMENTS)})
    _write_weights(tmp_path, "texture.pt", "texture", TextureRestorer(ch=16), {"ch": 16})
    im = ArrangingImaginer("ours", weights=tmp_path, device="cpu", counter="components")
    one = im.imagine(np.zeros((32, 48, 3), np.uint8))
    assert one.tidy_mask.shape == (32, 48) and one.tidy_rgb.shape == (32, 48, 3) and one.tidy_rgb.dtype == np.uint8
    big = im.imagine(np.zeros((3, 64, 96, 3), np.uint8))  # same aspect ratio: resized
    assert big.tidy_mask.shape == (3, 32, 48)
    with pytest.raises(ConfigError, match="uint8"):
        im.imagine(np.zeros((32, 48, 3), np.float32))
    with pytest.raises(ConfigError, match="aspect ratio"):
        im.imagine(np.zeros((32, 32, 3), np.uint8))
    with pytest.raises(ConfigError, match="tidy style"):
        im.imagine(np.zeros((32, 48, 3), np.uint8), style="zigzag")
    with pytest.raises(UnknownNameError, match="unknown imaginer .dalle."):
        make_imaginer("dalle", ImaginerRequest(weights=tmp_path))
    with pytest.raises(ConfigError, match="does not exist"):
        TranslatingImaginer("pix2pix", weights=tmp_path)


def test_evaluate_imagine_command_writes_every_method_and_the_figures(tiny_pairs, tiny_weights, tmp_path):
    from fetch_tidy.cli import main

    weights = tiny_weights

    out = tmp_path / "eval"
    args = ["evaluate", "imagine", "--data", *map(str, tiny_pairs), "--out", str(out), "--weights", str(weights)]
    assert main([*args, "--latency-images", "2"]) == 0
    res = json.loads((out / "results.json").read_text())
    assert set(res["summary"]) == {"ours", "no_latent", "pix2pix", "cyclegan", "rule", "ground_truth"}
    for m, s in res["summary"].items():
        for key in ("seg_miou", "tidy_miou", "count_consistency", "centroid_error_px", "psnr", "ssim", "latency_ms"):
            assert key in s, (m, key)
    assert {p["style"] for p in res["by_set"].values()} == {"rows", "columns"}
    assert res["summary"]["ground_truth"]["tidy_miou"] == 1.0
    assert res["summary"]["pix2pix"]["seg_miou"] is None
    assert res["summary"]["ours"]["scenes"] == 4  # two val pairs in ten, two datasets
    for fig in ("fig18_rgb.png", "fig19_masks.png"):
        assert (out / fig).stat().st_size > 1000
    read = ["evaluate", "imagine", "--data", *map(str, tiny_pairs), "--out", str(tmp_path / "read")]
    read += ["--weights", str(weights), "--imaginers", "ours", "--read-goals"]
    assert main([*read, "--latency-images", "0"]) == 0
    got = json.loads((tmp_path / "read" / "results.json").read_text())["summary"]
    for m in ("ours", "ground_truth"):
        assert 0.0 <= got[m]["goal_tidy"] <= 1.0 and 0.0 <= got[m]["goal_at_canonical"] <= 1.0
    assert res["summary"]["ours"]["goal_tidy"] is None  # not read unless asked
    assert main([*args, "--imaginers", "ours,magic"]) == 2
    assert main([*args, "--methods", "ours,magic"]) == 2  # the older name of the flag
    # The final evaluation reads only frozen test sets, once per model, and logs each reading.
    log = tmp_path / "log.md"
    final = [*args[:2], "--out", str(tmp_path / "final"), "--weights", str(weights), "--imaginers", "ours,rule"]
    final += ["--latency-images", "0", "--log", str(log), "--final"]
    test_set = _tiny_dataset(tmp_path / "test_rows", "rows", 1, role="test")
    assert main([*final, "--data", *map(str, tiny_pairs)]) == 2  # train sets: refused
    assert main([*final, "--data", str(test_set)]) == 0
    text = log.read_text()
    assert "- key: `" in text and "All test scenes (10)" in text
    assert main([*final, "--data", str(test_set)]) == 2  # the same weights on the same set: refused
    assert log.read_text() == text
    assert main([*args[:2], "--out", str(tmp_path / "val"), "--data", str(test_set), "--weights", str(weights)]) == 2
