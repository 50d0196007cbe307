"""The shipped goal-imagination weights load and reach their model cards' numbers on fresh scenes.

The scenes are generated here (new seeds, the real YCB meshes, the settings the weights were
trained with); the reference numbers are those ``benchmarks/imagine.py --cards`` measured on
the full test split and wrote to ``weights/metrics.json``.
"""

from __future__ import annotations

import functools
import json
from collections import Counter

import numpy as np
import pytest

from fetch_tidy.data.generate import GenerateConfig, generate
from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.arranging import ArrangingImaginer
from fetch_tidy.imagine.evaluation.evaluate import evaluate
from fetch_tidy.imagine.evaluation.test_set import FrozenTestSet
from fetch_tidy.imagine.weights import SHIPPED, load_weights
from fetch_tidy.scene.tidy import TidyStyle

#: How far a 20-scene measurement may fall below the card's full-test-split number.
TOLERANCE = {"seg_miou": 0.03, "tidy_miou": 0.08, "count_consistency": 0.25}


@pytest.fixture(scope="module")
def fresh_scenes(ycb_dir, tmp_path_factory):
    _, meta = load_weights(SHIPPED / "segment.pt")
    roots = []
    for k, style in enumerate(meta["styles"]):
        root = tmp_path_factory.mktemp("fresh") / style
        settings = {
            "ycb_dir": str(ycb_dir),
            "min_objects": 4,
            "max_objects": 8,
            "control": "joint",
            "arm_start": "tucked",
        }
        factory = functools.partial(FetchTidyEnv, **settings, tidy_style=TidyStyle(arrangement=style))
        cfg = GenerateConfig(
            pairs=10, views=("top",), size=tuple(meta["size"]), seed=900_000 + k, shard_size=10, role="test"
        )
        generate(root, cfg, factory, {**settings, "tidy_style": style}, progress=False)
        roots.append(root)
    return roots


def test_every_shipped_weights_file_loads_and_has_a_card():
    for name in ("segment", "instances", "arrange", "arrange_no_latent", "texture", "pix2pix", "cyclegan"):
        net, meta = load_weights(SHIPPED / f"{name}.pt")
        assert meta["steps"] > 0 and meta["size"] == [128, 96]
        card = (SHIPPED / f"{name}.md").read_text()
        assert "## Reproduce" in card and f"fetch-tidy train {meta['stage']}" in card


def test_shipped_weights_reach_their_cards_numbers(fresh_scenes, tmp_path):
    cards = json.loads((SHIPPED / "metrics.json").read_text())
    im = ArrangingImaginer("ours", device="cpu")
    res = evaluate(
        fresh_scenes,
        tmp_path,
        lambda: {"ours": im},
        final=True,
        latency_images=0,
        progress=False,
    )
    got = res["summary"]["ours"]
    assert got["scenes"] == 20
    for key, tol in TOLERANCE.items():
        assert got[key] >= cards["ours"][key] - tol, (key, got[key], cards["ours"][key])


def test_a_goal_asked_for_at_a_larger_size_is_the_same_goal_with_finer_edges(fresh_scenes):
    rgb = FrozenTestSet(fresh_scenes[0]).pair(0)["rgb"][0, 0]
    small = ArrangingImaginer("ours", device="cpu").imagine(rgb)
    large = ArrangingImaginer("ours", device="cpu", goal_size=(256, 192)).imagine(rgb)
    assert small.tidy_mask.shape == (96, 128) and large.tidy_mask.shape == (192, 256)
    assert large.tidy_rgb.shape == small.tidy_rgb.shape  # only the mask is resized
    # Each model pixel is four goal pixels; they agree with it wherever it is not on an edge.
    agree = (large.tidy_mask.reshape(96, 2, 128, 2) == small.tidy_mask[:, None, :, None]).mean()
    assert agree > 0.95
    assert set(np.unique(large.tidy_mask)) == set(np.unique(small.tidy_mask))
    with pytest.raises(ConfigError, match="goal_size"):
        ArrangingImaginer("ours", device="cpu", goal_size=(0, 96))


def test_the_goal_is_imagined_for_the_objects_it_is_given(fresh_scenes):
    """Given the objects (e.g. the counter's, held to what a robot read with depth), the imaginer
    imagines a goal holding those and no others; found objects for another batch are refused."""
    rgb = FrozenTestSet(fresh_scenes[0]).pair(0)["rgb"][0, 0]
    im = ArrangingImaginer("ours", device="cpu")
    counted = im.counter.centres(im.segment_rgb(rgb))[0]
    assert len(counted) >= 4
    fewer = counted[:-1]  # as if the reading had not confirmed the last object the counter found
    goal = im.imagine(rgb, found=fewer)
    assert im.counter.count(goal.tidy_mask)[0] == Counter(c for c, _, _ in fewer)
    assert im.counter.count(im.imagine(rgb).tidy_mask)[0] == Counter(c for c, _, _ in counted)
    with pytest.raises(ConfigError, match="found objects for 2 images"):
        im.imagine(rgb[None], found=[fewer, fewer])
    for bad in ((0, 10.0, 10.0), (99, 10.0, 10.0), (4, 1000.0, 10.0)):  # the table, no class, off the image
        with pytest.raises(ConfigError, match="class ids are 3-12"):
            im.imagine(rgb, found=[bad])


def test_the_learned_goal_carries_the_headings_its_style_was_taught(fresh_scenes):
    """Rows stand a gelatin box along the row, columns along the column: the goal says which, so the
    reader of its few-pixel silhouette need not guess; a style the weights never learned is refused
    with what to do instead."""
    rgb = FrozenTestSet(fresh_scenes[0]).pair(0)["rgb"][0, 0]
    im = ArrangingImaginer("ours", device="cpu")
    rows, columns = (im.imagine(rgb, style=s).headings for s in ("rows", "columns"))
    assert "005_tomato_soup_can" not in rows  # a can looks the same at every heading
    box = "009_gelatin_box"
    assert abs(np.remainder(rows[box] - columns[box], np.pi) - np.pi / 2) < 0.01
    in_place = im.imagine(rgb, style="in_place").headings  # in_place stands its objects as rows does
    assert in_place.keys() == rows.keys() and all(abs(in_place[k] - rows[k]) < 1e-6 for k in rows)
    with pytest.raises(ConfigError, match="--imaginer rule"):
        ArrangingImaginer("no_latent", device="cpu", arrangement="arrange_no_latent.pt").imagine(rgb, style="in_place")


def test_goals_read_as_the_robot_reads_them_tell_a_tidy_table_from_a_messy_one(fresh_scenes, ycb_dir):
    from fetch_tidy.imagine.evaluation.goal_reading import GoalReading
    from fetch_tidy.perception.geometric import model_shapes

    env = FetchTidyEnv(ycb_dir=str(ycb_dir), max_objects=8)
    shapes = model_shapes(env.scene)
    env.close()
    _, meta = load_weights(SHIPPED / "segment.pt")
    areas = {int(k): float(v) for k, v in meta["object_area_px"].items()}
    tidy, at_goal, messy_tidy, messy_at_goal = [], [], [], []
    for root in fresh_scenes:
        ds = FrozenTestSet(root)
        reading = GoalReading(shapes, areas, tuple(meta["size"]), ds.tidy_style)
        for i in ds.pairs:
            p = ds.pair(i)
            for k, (a, b) in ((1, (tidy, at_goal)), (0, (messy_tidy, messy_at_goal))):
                camera = (p["intrinsics"][0], p["extrinsics"][k, 0])
                verdict = reading.judge(p["semantic"][k, 0], p["classes"], p["poses"][1], *camera)
                a.append(verdict[0])
                b.append(verdict[1])
    # The true tidy masks read as tidy tables at their own poses; the messy ones as neither.
    assert np.mean(tidy) >= 0.9 and np.mean(at_goal) >= 0.85, (np.mean(tidy), np.mean(at_goal))
    assert np.mean(messy_tidy) <= 0.2 and not any(messy_at_goal)


def test_imagine_command_writes_the_strip(ycb_dir, tmp_path):
    from fetch_tidy.cli import main

    out = tmp_path / "imagine.png"
    code = main(["imagine", "--ycb-dir", str(ycb_dir), "--seed", "5", "--out", str(out)])
    assert code in (0, 1)  # 1: the imagined counts differ from the table's (reported, not an error)
    assert out.stat().st_size > 2000


def test_the_dope_style_reader_reads_a_goal_whose_mask_is_larger_than_its_rgb(fresh_scenes):
    """A learned imaginer gives its mask at the agent's goal size and its RGB at the model's; the
    DOPE-style reader scales each to the network's size, so it reads the same targets as from the
    goal at the model's size, near the true tidy poses."""
    from collections import Counter

    from fetch_tidy.perception.camera import Camera
    from fetch_tidy.perception.estimators import ESTIMATORS, GoalView
    from fetch_tidy.scene.catalog import OBJECT_NAMES
    from fetch_tidy.scene.table import Table

    ds = FrozenTestSet(fresh_scenes[0])
    p = ds.pair(0)
    names = [OBJECT_NAMES[int(c)] for c in p["classes"] if c >= 0]
    truth = p["poses"][1][p["classes"] >= 0][:, :2]
    K, T = (np.asarray(a, np.float64) for a in (p["intrinsics"][0], p["extrinsics"][1, 0]))
    camera = Camera(K, T, (128, 96))
    reader = ESTIMATORS.get("dope").make(None)
    read = []
    for size in (None, (256, 192)):
        imaginer = ArrangingImaginer("ours", device="cpu", goal_size=size)
        goal = imaginer.imagine(p["rgb"][0, 0])
        h, w = goal.tidy_mask.shape
        view = GoalView(goal, imaginer, camera.at_size(w, h), None, Table(), dict(Counter(names)), TidyStyle())
        targets = reader.read(view)
        assert sorted(targets.names) == sorted(names)
        read.append(targets)
    for name in set(names):
        small = np.sort(read[0].poses[[n == name for n in read[0].names], :2], 0)
        large = np.sort(read[1].poses[[n == name for n in read[1].names], :2], 0)
        near = np.sort(truth[[n == name for n in names]], 0)
        assert np.abs(large - small).max() < 0.02, name
        assert np.abs(large - near).max() < 0.05, name
