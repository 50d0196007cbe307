"""Matching current objects to imagined targets: merged, extra and missing instances are resolved and recorded."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.perception.camera import Camera
from fetch_tidy.perception.geometric import GeometricEstimator
from fetch_tidy.perception.matching import assign_targets, free_spot, goal_targets
from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT
from fetch_tidy.scene.footprint import footprints_overlap

CANS = ["005_tomato_soup_can"] * 3
NAMES = [*CANS, "003_cracker_box", "009_gelatin_box"]


@pytest.fixture(scope="module")
def tidy_view():
    env = FetchTidyEnv(object_set="proxy", control="joint", arm_start="tucked")
    env.reset(seed=0, options={"objects": NAMES})
    env.arrange(env.goal_poses)
    w, h = 128, 96
    cam = Camera.of(env.model, env.data, env.scene.camera_ids["top"], w, h)
    mask = env.render_images("top", w, h, ("segmentation",))["segmentation"][0]
    yield env, GeometricEstimator(cam, env.config.table.height), mask
    env.close()


def _counts(names):
    return {n: names.count(n) for n in set(names)}


def _cls(name):
    return SEG_FIRST_OBJECT + OBJECT_NAMES.index(name)


def test_a_goal_holding_the_tables_objects_needs_no_fix(tidy_view):
    env, cam, mask = tidy_view
    t = goal_targets(mask, cam, env.config.table, _counts(NAMES))
    assert t.count_consistent and sorted(t.names) == sorted(NAMES)
    targets = assign_targets(NAMES, env.goal_poses[:, :2] + 0.002, t)
    assert np.abs(targets[:, :2] - env.goal_poses[:, :2]).max() < 0.02


def test_merged_cans_are_split_with_the_known_count(tidy_view):
    env, cam, mask = tidy_view
    merged = mask.copy()
    uv = cam.cam.project([[x, y, env.config.table.height + 0.05] for x, y, _ in env.goal_poses[:3]])
    for a, b in zip(uv, uv[1:], strict=False):  # a thin bridge across each gap: one blob of three cans
        cv2.line(merged, tuple(int(v) for v in a), tuple(int(v) for v in b), int(_cls(CANS[0])), 1)
    assert cv2.connectedComponents((merged == _cls(CANS[0])).astype(np.uint8))[0] == 2
    t = goal_targets(merged, cam, env.config.table, _counts(NAMES))
    assert t.names.count(CANS[0]) == 3
    assert not any("added" in f or "dropped" in f for f in t.fixes)
    got = np.sort(t.poses[[i for i, n in enumerate(t.names) if n == CANS[0]], 1])
    assert np.abs(got - np.sort(env.goal_poses[:3, 1])).max() < 0.03


def test_an_extra_class_is_dropped_and_a_missing_object_added_beside_its_group(tidy_view):
    env, cam, mask = tidy_view
    fewer = [n for n in NAMES if n != "009_gelatin_box"] + [CANS[0]]  # the table: 4 cans, no gelatin box
    t = goal_targets(mask, cam, env.config.table, _counts(fewer))
    assert sorted(t.names) == sorted(fewer)
    assert any("dropped 1 extra 009_gelatin_box" in f for f in t.fixes)
    assert any("added a missing 005_tomato_soup_can" in f for f in t.fixes)
    cans = t.poses[[i for i, n in enumerate(t.names) if n == CANS[0]]]
    new = cans[-1]
    # beside its group: within one can and a gap of another can
    assert min(np.linalg.norm(c[:2] - new[:2]) for c in cans[:-1]) < 0.12
    for n, p in zip(t.names[:-1], t.poses[:-1], strict=True):
        assert not footprints_overlap(CANS[0], tuple(new), n, tuple(p))


def test_free_spot_is_none_when_nothing_fits(tidy_view):
    env, *_ = tidy_view
    assert free_spot(CANS[0], [], [], env.config.table) is not None
    crowded = [np.array([x, y, 0.0]) for x in np.arange(0.3, 1.1, 0.05) for y in np.arange(-0.7, 0.7, 0.05)]
    assert free_spot(CANS[0], [CANS[0]] * len(crowded), crowded, env.config.table) is None


def test_estimated_targets_keep_the_best_up_to_the_count_and_add_the_missing(tidy_view):
    from fetch_tidy.perception.geometric import ObjectEstimate
    from fetch_tidy.perception.matching import targets_from_estimates

    env, *_ = tidy_view
    g = env.goal_poses
    est = [
        ObjectEstimate(CANS[0], g[0].copy(), 0.9, 0),
        ObjectEstimate(CANS[0], g[1].copy(), 0.8, 0),
        ObjectEstimate(CANS[0], g[2].copy(), 0.7, 0),
        ObjectEstimate(CANS[0], g[1] + [0.2, 0.0, 0.0], 0.1, 0),  # a weak ghost: dropped
        ObjectEstimate("003_cracker_box", g[3] + [0.0, 0.0, 0.1], 0.9, 0),  # turned 6 deg: squared
    ]
    t = targets_from_estimates(est, env.config.table, _counts(NAMES))
    assert sorted(t.names) == sorted(NAMES)
    assert any("dropped 1 extra 005_tomato_soup_can" in f for f in t.fixes)
    assert sum("added a missing 009_gelatin_box" in f for f in t.fixes) == 1
    box = t.poses[t.names.index("003_cracker_box")]
    assert abs(box[2] - g[3, 2]) < 1e-9
    assert not any(np.allclose(p[:2], g[1, :2] + [0.2, 0.0]) for p in t.poses)


def test_a_taught_heading_wins_over_a_box_drawn_a_quarter_turn_off(tidy_view):
    """An arranger's goal may draw a nearly square box turned 90 degrees; the heading the style's
    examples give its class (the goal's ``headings``) is read instead of the silhouette's."""
    env, cam, mask = tidy_view
    box = "009_gelatin_box"
    k = NAMES.index(box)
    turned = mask.copy()
    ys, xs = np.nonzero(mask == _cls(box))
    cy, cx = ys.mean(), xs.mean()
    turned[ys, xs] = 0
    rot_y = np.clip(np.round(cy + (xs - cx)).astype(int), 0, mask.shape[0] - 1)
    rot_x = np.clip(np.round(cx - (ys - cy)).astype(int), 0, mask.shape[1] - 1)
    turned[rot_y, rot_x] = _cls(box)
    true_yaw = env.goal_poses[k, 2]

    def yaw_error(t):
        (i,) = [j for j, n in enumerate(t.names) if n == box]
        return abs(np.remainder(t.poses[i, 2] - true_yaw + np.pi / 2, np.pi) - np.pi / 2)

    drawn = goal_targets(turned, cam, env.config.table, _counts(NAMES))
    assert yaw_error(drawn) > np.pi / 4  # the silhouette says a quarter turn
    taught = goal_targets(turned, cam, env.config.table, _counts(NAMES), headings={box: float(true_yaw) % np.pi})
    assert yaw_error(taught) < 1e-6
    others = [j for j, n in enumerate(taught.names) if n != box]
    np.testing.assert_allclose(taught.poses[others], drawn.poses[others])
