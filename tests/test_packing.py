"""Line packing: with a line style's numbers it is that style; the numbers are learned from examples
and then hold for object counts the examples never had; a layout that is not lines is left alone."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from fetch_tidy.errors import ConfigError
from fetch_tidy.imagine.networks.packing import LinePacking, line_coefficients, project_places
from fetch_tidy.imagine.training.fit_packing import PackFit, fit_style
from fetch_tidy.scene.catalog import OBJECT_NAMES, object_info
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import TidyStyle, _area, _band, tidy_layout

#: A top camera like the env's (world -> pixels of a 128 x 96 image).
K = np.array([[103.0, 0.0, 63.5], [0.0, 103.0, 47.5], [0.0, 0.0, 1.0]])
T = np.array([[0.0, -1.0, 0.0, 0.0], [-0.9762, 0.0, -0.2169, 0.7549], [0.2169, 0.0, -0.9762, 1.6454]])
CAMERA = torch.tensor(K @ T)
SIZE = (128, 96)
LIFT = 0.5


def _rule_numbers(arrangement: str) -> dict:
    """The numbers of a built-in line style, read off its rule."""
    table, style = Table(), TidyStyle()
    near, far = _band(table)
    middle = ((near + far) / 2, table.center[1])
    classes = np.arange(len(OBJECT_NAMES), dtype=float)
    if arrangement == "columns":
        frame, width, key = (0.0, 1.0), far - near, classes
    else:
        frame, width = (math.pi / 2, -1.0), 2 * table.work_half_width
        key = classes if arrangement == "rows" else -np.array([_area(n) for n in OBJECT_NAMES])
    group_gap = style.gap if arrangement == "size" else style.group_gap
    return {
        "key": key,
        "angle": frame[0],
        "sign": frame[1],
        "spacing": np.array([style.gap, group_gap, style.row_gap]),
        "centre": np.array(middle),
        "lift": LIFT,
        "width": width,
    }


def _rule_places(names: list[str], arrangement: str) -> np.ndarray:
    """The rule's goals seen by the camera, each object's middle ``LIFT`` of its height up."""
    goals = tidy_layout(names, Table(), TidyStyle(arrangement=arrangement))
    z = Table().height + LIFT * np.array([object_info(n).height for n in names])
    uvw = np.concatenate([goals[:, :2], z[:, None], np.ones((len(names), 1))], 1) @ (K @ T).T
    px = uvw[:, :2] / uvw[:, 2:3]
    return np.stack([2 * px[:, 0] / (SIZE[0] - 1) - 1, 2 * px[:, 1] / (SIZE[1] - 1) - 1], 1)


def _scenes(rng: np.random.Generator, n: int, counts: tuple[int, int], arrangement: str) -> list:
    """``n`` scenes of random classes (ranks in the order the rule lines a class up), that fit."""
    out = []
    while len(out) < n:
        cls = sorted(int(c) for c in rng.integers(0, len(OBJECT_NAMES), int(rng.integers(*counts))))
        names = [OBJECT_NAMES[c] for c in cls]
        try:
            xy = _rule_places(names, arrangement)
        except Exception:  # the rule found no room: not an example
            continue
        rank = [cls[:k].count(c) for k, c in enumerate(cls)]
        out.append((cls, rank, [tuple(p) for p in xy]))
    return out


def _packed(fit: dict, cls: list[int], rank: list[int]) -> np.ndarray:
    coef = line_coefficients(cls, rank, fit["key"], fit["spacing"][0], fit["spacing"][1], fit["width"])
    n = len(cls)
    return project_places(
        torch.from_numpy(coef),
        torch.tensor(cls),
        torch.full((n,), float(fit["angle"]), dtype=torch.float64),
        torch.full((n,), float(fit["sign"]), dtype=torch.float64),
        torch.tensor(np.asarray(fit["spacing"]), dtype=torch.float64).expand(n, 3),
        torch.tensor(np.asarray(fit["centre"]), dtype=torch.float64).expand(n, 2),
        torch.full((n,), float(fit["lift"]), dtype=torch.float64),
        CAMERA,
        SIZE,
    ).numpy()


@pytest.mark.parametrize("arrangement", ["rows", "columns", "size"])
def test_the_packing_with_a_line_styles_numbers_is_that_style(arrangement):
    rng = np.random.default_rng(1)
    numbers = _rule_numbers(arrangement)
    for cls, rank, xy in _scenes(rng, 40, (1, 11), arrangement):
        np.testing.assert_allclose(_packed(numbers, cls, rank), np.array(xy), atol=1e-6)
    # The numbers matter: a shorter line breaks a full one.
    cls = [1, 1, 1, 2, 2, 3, 3, 4]
    shorter = {**numbers, "width": numbers["width"] / 2}
    assert (
        np.abs(_packed(shorter, cls, [0, 1, 2, 0, 1, 0, 1, 0]) - _packed(numbers, cls, [0, 1, 2, 0, 1, 0, 1, 0])).max()
        > 0.05
    )


FAST = PackFit(brief_steps=30, steps=200, widths=(0.2, 1.5, 0.05))


def test_a_line_style_is_learned_from_examples_and_holds_for_more_objects():
    rng = np.random.default_rng(2)
    examples = _scenes(rng, 150, (4, 9), "size")  # 4-8 objects, as the training sets
    fit, report = fit_style(examples, CAMERA, SIZE, FAST)
    assert report["accepted"] == 1.0 and report["share_within"] >= 0.95, report
    assert fit["spacing"][0] == pytest.approx(0.03, abs=0.005)
    assert abs(fit["width"] - 0.9) < 0.051
    scale = np.array([(SIZE[0] - 1) / 2, (SIZE[1] - 1) / 2])
    errors = [
        np.linalg.norm((_packed(fit, cls, rank) - np.array(xy)) * scale, axis=1)
        for cls, rank, xy in _scenes(rng, 30, (9, 11), "size")  # 9-10 objects: never in the examples
    ]
    e = np.concatenate(errors)
    assert np.median(e) < 0.5 and (e < 3).mean() >= 0.95, (np.median(e), (e < 3).mean())


def test_a_layout_that_is_not_lines_is_left_to_the_placer():
    rng = np.random.default_rng(3)
    examples = [(c, r, [tuple(rng.uniform(-0.8, 0.8, 2)) for _ in c]) for c, r, _ in _scenes(rng, 60, (4, 9), "rows")]
    _, report = fit_style(examples, CAMERA, SIZE, FAST)
    assert report["accepted"] == 0.0 and report["share_within"] < 0.5


def test_only_fitted_styles_get_packed_places():
    packing = LinePacking(n_styles=2)
    packing.camera.copy_(CAMERA)
    packing.image_size.copy_(torch.tensor(SIZE))
    packing.set_style(0, _rule_numbers("rows"))
    cls = [1, 1, 3, 5]
    img = torch.tensor([0, 0, 0, 0, 1, 1, 1, 1])
    cls_t = torch.tensor(cls * 2)
    rank = torch.tensor([0, 1, 0, 0] * 2)
    places, has = packing(img, cls_t, rank, torch.tensor([0, 1]))
    assert has.tolist() == [True] * 4 + [False] * 4
    want = _rule_places([OBJECT_NAMES[c] for c in cls], "rows")
    np.testing.assert_allclose(places[:4].numpy(), want, atol=1e-5)
    assert not places[4:].any()


def test_the_arranger_places_packed_styles_by_the_packing_and_others_by_its_placer():
    from fetch_tidy.imagine.networks.arranger import Arranger

    net = Arranger(ngf=4, style_names=["rows", "in_place"], packing=True).eval()
    assert net.packing is not None
    net.packing.camera.copy_(CAMERA)
    net.packing.image_size.copy_(torch.tensor(SIZE))
    net.packing.set_style(0, _rule_numbers("rows"))
    img = torch.tensor([0, 0, 0, 1, 1, 1])
    cls, rank = torch.tensor([1, 1, 4] * 2), torch.tensor([0, 1, 0] * 2)
    counts = torch.zeros(2, 10, dtype=torch.long)
    counts[:, 1], counts[:, 4] = 2, 1
    style = torch.tensor([0, 1])
    with torch.no_grad():
        got = net.places(img, cls, rank, counts, style)
        placer = net.placer(img, cls, rank, counts, style)
    want = _rule_places([OBJECT_NAMES[c] for c in (1, 1, 4)], "rows")
    np.testing.assert_allclose(got[:3].numpy(), want, atol=1e-5)
    torch.testing.assert_close(got[3:], placer[3:])


def test_the_line_length_is_refined_to_break_lines_where_the_examples_do():
    """Gaps fitted a millimetre wide break lines that end just short of the bar; the finer search of
    the line length, counting whole scenes, moves the bar so that they break as the examples do."""
    from fetch_tidy.imagine.training.fit_packing import _Fit, _Fitter

    rng = np.random.default_rng(5)
    examples = _scenes(rng, 300, (4, 9), "rows")
    numbers = _rule_numbers("rows")
    fitter = _Fitter(examples, CAMERA, SIZE, PackFit())
    fit = _Fit((numbers["angle"], numbers["sign"]), numbers["centre"])
    fit.key, fit.width = numbers["key"], numbers["width"]
    with torch.no_grad():
        fit.p[:] = torch.tensor([0.03, 0.0615, 0.06, *numbers["centre"], LIFT], dtype=torch.float64)
    idx = list(range(len(examples)))

    def wrong() -> int:
        ends = np.cumsum([len(c) for c, _, _ in examples])[:-1]
        return sum(float(e.max()) > 3.0 for e in np.split(fitter.errors(fit, idx), ends))

    before = wrong()
    fitter.refine_width(fit, idx)
    assert before > 0 and wrong() < before, (before, wrong())
    assert numbers["width"] < fit.width <= numbers["width"] + 0.01


def test_each_classes_heading_is_learned_where_the_examples_agree():
    from fetch_tidy.imagine.training.fit_packing import fit_headings

    rng = np.random.default_rng(0)
    box, bottle, can = (OBJECT_NAMES.index(n) for n in ("009_gelatin_box", "006_mustard_bottle", "005_tomato_soup_can"))
    objects = [(box, math.pi / 2 + rng.normal(0, 0.02) + math.pi * rng.integers(2)) for _ in range(40)]
    objects += [(bottle, float(rng.choice([0.0, math.pi / 2]))) for _ in range(40)]  # half one way, half the other
    objects += [(can, 0.3) for _ in range(40)]
    fit = fit_headings(objects)
    assert fit["heading_known"].tolist() == [c == box for c in range(len(fit["heading_known"]))]
    assert abs(fit["heading"][box] - math.pi / 2) < 0.02

    packing = LinePacking(n_styles=2)
    packing.set_style(1, {**_rule_numbers("columns"), **fit})
    assert packing.headings(0) == {}  # not fitted
    assert list(packing.headings(1)) == ["009_gelatin_box"]


def test_a_packing_saved_before_headings_and_anchored_lines_loads_with_neither():
    from fetch_tidy.imagine.networks.packing import LATER_BUFFERS

    packing = LinePacking(n_styles=2)
    packing.set_style(0, {**_rule_numbers("rows"), "anchored": True, "seen_lift": np.full(10, 0.5)})
    old = {k: v for k, v in packing.state_dict().items() if k not in LATER_BUFFERS}
    again = LinePacking(n_styles=2)
    again.load_state_dict(old)
    assert bool(again.fitted[0]) and again.headings(0) == {} and not again.anchored.any()
    assert torch.equal(again.width, packing.width)


def _in_place_scenes(rng: np.random.Generator, n: int, counts: tuple[int, int]) -> list:
    """``n`` ``in_place`` scenes: (classes, ranks, true tidy places, messy-scene features), each
    object seen where it stands now (its middle ``LIFT`` of its height up), as a counter finds it."""
    table = Table()
    out = []
    while len(out) < n:
        cls = [int(c) for c in rng.integers(0, len(OBJECT_NAMES), int(rng.integers(*counts)))]
        names = [OBJECT_NAMES[c] for c in cls]
        at = np.stack([rng.uniform(0.45, 0.8, len(cls)), rng.uniform(-0.45, 0.45, len(cls))], 1)
        try:
            goals = tidy_layout(names, table, TidyStyle(arrangement="in_place"), at=at)
        except Exception:  # no room: not an example
            continue
        z = table.height + LIFT * np.array([object_info(n).height for n in names])

        def seen(xy: np.ndarray, z: np.ndarray = z) -> np.ndarray:
            uvw = np.concatenate([xy, z[:, None], np.ones((len(xy), 1))], 1) @ (K @ T).T
            px = uvw[:, :2] / uvw[:, 2:3]
            return np.stack([2 * px[:, 0] / (SIZE[0] - 1) - 1, 2 * px[:, 1] / (SIZE[1] - 1) - 1], 1)

        where = np.zeros((len(cls), 6), np.float32)
        where[:, :2], where[:, 5] = seen(at), 1.0
        rank = [cls[:k].count(c) for k, c in enumerate(cls)]
        out.append((cls, rank, [tuple(p) for p in seen(goals[:, :2])], where))
    return out


def test_a_style_whose_lines_stand_where_the_objects_are_is_learned_as_anchored_lines():
    """``in_place``: no one set of line numbers explains it, since its lines stand where each class's
    objects are; given where they stand in the messy images, the fit finds anchored lines, and the
    packing then moves a line when only the objects' positions change."""
    rng = np.random.default_rng(4)
    scenes = _in_place_scenes(rng, 80, (4, 9))
    examples, where = [s[:3] for s in scenes], [s[3] for s in scenes]
    cfg = PackFit(
        brief_steps=20,
        steps=100,
        widths=(0.2, 1.5, 0.05),
        anchor_lifts=(0.25, 0.75, 0.25),
        anchor_group_gaps=(0.0, 0.12, 0.01),
        anchor_sample=60,
    )
    fit, report = fit_style(examples, CAMERA, SIZE, cfg, where=where)
    assert report["accepted"] == 1.0 and report["anchored"] == 1.0, report
    assert report["lines_share_within"] < 0.5 and report["share_within"] >= 0.95, report
    assert fit["spacing"][0] == pytest.approx(0.03, abs=0.003)
    assert fit["spacing"][1] == pytest.approx(0.06, abs=0.015)

    packing = LinePacking(n_styles=1)
    packing.camera.copy_(CAMERA)
    packing.image_size.copy_(torch.tensor(SIZE))
    packing.set_style(0, fit)
    scale = np.array([(SIZE[0] - 1) / 2, (SIZE[1] - 1) / 2])
    errors = []
    for cls, _, xy, feats in _in_place_scenes(rng, 20, (9, 11)):  # more objects than the examples had
        n = len(cls)
        with torch.no_grad():
            got, has = packing(
                torch.zeros(n, dtype=torch.long),
                torch.tensor(cls),
                torch.tensor([cls[:k].count(c) for k, c in enumerate(cls)]),
                torch.tensor([0]),
                torch.from_numpy(feats),
            )
        assert has.all()
        errors.append(np.linalg.norm((got.numpy() - np.array(xy)) * scale, axis=1))
    e = np.concatenate(errors)
    assert (e < 3).mean() >= 0.95, (e < 3).mean()

    cls = [1, 1, 5]
    feats = np.zeros((3, 6), np.float32)
    feats[:, 5] = 1.0
    feats[:, :2] = [[-0.5, 0.5], [-0.4, 0.6], [0.5, 0.3]]
    tokens = (torch.zeros(3, dtype=torch.long), torch.tensor(cls), torch.tensor([0, 1, 0]), torch.tensor([0]))
    with torch.no_grad():
        before = packing(*tokens, torch.from_numpy(feats))[0]
        feats[:2, 0] += 0.6  # the two cracker boxes stand elsewhere now
        after = packing(*tokens, torch.from_numpy(feats))[0]
    assert (after[:2] - before[:2]).abs().max() > 0.2
    with pytest.raises(ConfigError, match="where"):
        packing(*tokens)

    from fetch_tidy.imagine.networks.arranger import Arranger

    net = Arranger(ngf=4, style_names=["in_place"], packing=True).eval()
    assert net.packing is not None
    net.packing.load_state_dict(packing.state_dict())
    counts = torch.zeros(1, 10, dtype=torch.long)
    counts[0, 1], counts[0, 5] = 2, 1
    with torch.no_grad():  # the arranger's places of an anchored style are the packing's, read off the scene
        got = net.places(*tokens[:3], counts, tokens[3], where=torch.from_numpy(feats))
    torch.testing.assert_close(got, after)
