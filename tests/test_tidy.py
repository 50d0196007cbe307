"""The canonical tidy rule: pure, collision-free, reachable (checked with IK), grouped by class."""

from __future__ import annotations

import numpy as np
import pytest

from fetch_tidy.envs.config import DEFAULT_OBJECTS
from fetch_tidy.errors import SceneError
from fetch_tidy.motion.ik import ArmIK
from fetch_tidy.scene.catalog import OBJECT_NAMES, object_info
from fetch_tidy.scene.messy import sample_classes, sample_drop_poses
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import TidyStyle, oriented_extents, tidy_layout

TABLE = Table()


def _boxes(names, poses):
    out = []
    for n, (x, y, _) in zip(names, poses, strict=True):
        _, ex, ey = oriented_extents(n)
        out.append((x - ex / 2, x + ex / 2, y - ey / 2, y + ey / 2))
    return out


def _min_clearance(names, poses) -> float:
    boxes = _boxes(names, poses)
    best = np.inf
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            a, b = boxes[i], boxes[j]
            dx = max(b[0] - a[1], a[0] - b[1])
            dy = max(b[2] - a[3], a[2] - b[3])
            best = min(best, max(dx, dy))
    return best


def _draws():
    rng = np.random.default_rng(7)
    for n in range(1, 11):
        for _ in range(4):
            yield sample_classes(rng, DEFAULT_OBJECTS, n, TABLE)


@pytest.mark.parametrize("names", list(_draws()), ids=lambda ns: f"{len(ns)}objs")
def test_layout_collision_free_and_on_table(names):
    poses = tidy_layout(names, TABLE)
    assert poses.shape == (len(names), 3)
    if len(names) > 1:
        assert _min_clearance(names, poses) >= TidyStyle().gap - 1e-9
    for (x0, x1, y0, y1), (x, y, _) in zip(_boxes(names, poses), poses, strict=True):
        assert TABLE.footprint_on_table([(x0, y0), (x1, y1)])
        assert TABLE.reachable(x, y)


def test_all_ten_objects_fit_and_are_reachable_by_ik():
    names = list(OBJECT_NAMES)
    poses = tidy_layout(names, TABLE)
    ik = ArmIK()
    seeds = [np.array([0.2, 0.0, 0.6, 0.0, 1.5, 0.0, 1.0, 0.0]), np.array([0.35, 0, 0.3, 0, 1.2, 0, 1.4, 0])]
    for n, (x, y, _) in zip(names, poses, strict=True):
        grasp_z = TABLE.height + min(object_info(n).height / 2, 0.05)
        assert any(ik.solve([x, y, grasp_z], seed=s).converged for s in seeds), n


def test_layout_is_pure_and_grouped():
    names = ["004_sugar_box", "010_potted_meat_can", "004_sugar_box", "003_cracker_box"]
    a = tidy_layout(names, TABLE)
    b = tidy_layout(list(names), TABLE)
    np.testing.assert_array_equal(a, b)
    # Same-class objects share a row and a yaw and sit next to each other.
    i, j = 0, 2
    assert a[i, 0] == a[j, 0] and a[i, 2] == a[j, 2]
    assert abs(a[i, 1] - a[j, 1]) < abs(a[i, 1] - a[1, 1]) or abs(a[i, 1] - a[j, 1]) < abs(a[j, 1] - a[1, 1])
    # Groups in catalogue order along the row: cracker (left, +y), then sugar, then potted meat.
    assert a[3, 1] > max(a[0, 1], a[2, 1]) > a[1, 1]


def test_too_many_large_objects_is_a_clear_error():
    with pytest.raises(SceneError, match="fewer"):
        tidy_layout(["035_power_drill"] * 10, TABLE)


def test_drop_poses_do_not_overlap_and_are_reachable():
    rng = np.random.default_rng(3)
    names = sample_classes(rng, DEFAULT_OBJECTS, 8, TABLE)
    poses = sample_drop_poses(rng, names, TABLE)
    for i in range(len(names)):
        assert TABLE.reachable(poses[i, 0], poses[i, 1])
        for j in range(i + 1, len(names)):
            d = np.hypot(*(poses[i, :2] - poses[j, :2]))
            assert d >= object_info(names[i]).footprint_radius + object_info(names[j]).footprint_radius


@pytest.mark.parametrize("arrangement", ["columns", "size"])
def test_other_styles_give_reachable_non_overlapping_upright_layouts(arrangement):
    from fetch_tidy.scene.footprint import footprints_overlap
    from fetch_tidy.scene.tidy import TidyStyle

    style = TidyStyle(arrangement=arrangement)
    rng = np.random.default_rng(11)
    for _ in range(30):
        names = sample_classes(rng, DEFAULT_OBJECTS, int(rng.integers(4, 9)), TABLE, style)
        goals = tidy_layout(names, TABLE, style)
        assert all(TABLE.reachable(x, y) for x, y, _ in goals)
        for i in range(len(names)):
            for j in range(i + 1, len(names)):
                assert not footprints_overlap(names[i], tuple(goals[i]), names[j], tuple(goals[j]), 0.02)
    canonical = tidy_layout(names, TABLE)
    assert not np.allclose(canonical[:, :2], goals[:, :2])  # a different arrangement


def test_columns_run_front_to_back_by_class():
    from fetch_tidy.scene.tidy import TidyStyle

    names = ["005_tomato_soup_can"] * 3 + ["009_gelatin_box"] * 2
    goals = tidy_layout(names, TABLE, TidyStyle(arrangement="columns"))
    assert np.ptp(goals[:3, 1]) < 1e-9 and np.ptp(goals[:3, 0]) > 0.1  # the cans share a line along x
    assert abs(goals[3, 1] - goals[0, 1]) > 0.05  # the boxes stand in another line


def test_unknown_style_is_rejected():
    from fetch_tidy.errors import ConfigError
    from fetch_tidy.scene.tidy import TidyStyle

    with pytest.raises(ConfigError, match="rows, columns, size"):
        TidyStyle(arrangement="spiral")


def test_in_place_lines_each_class_up_near_where_its_objects_stand():
    from fetch_tidy.scene.footprint import footprints_overlap
    from fetch_tidy.scene.tidy import reads_scene

    style = TidyStyle(arrangement="in_place")
    assert reads_scene("in_place") and not reads_scene("rows")
    rng = np.random.default_rng(5)
    far = 0
    for _ in range(40):
        names = sample_classes(rng, DEFAULT_OBJECTS, int(rng.integers(4, 9)), TABLE, style)
        at = sample_drop_poses(rng, names, TABLE)[:, :2]
        goals = tidy_layout(names, TABLE, style, at=at)
        assert all(TABLE.reachable(x, y) for x, y, _ in goals)
        for i in range(len(names)):
            for j in range(i + 1, len(names)):
                assert not footprints_overlap(names[i], tuple(goals[i]), names[j], tuple(goals[j]), 0.02)
        for cls in {object_info(n).class_id for n in names}:
            k = [i for i, n in enumerate(names) if object_info(n).class_id == cls]
            assert np.ptp(goals[k, 0]) < 1e-9  # one line across the table
            far = max(far, float(np.linalg.norm(goals[k, :2].mean(0) - at[k].mean(0))))
            order = [k[i] for i in np.argsort(-at[k, 1])]
            assert list(np.argsort(-goals[order, 1])) == list(range(len(k)))  # left to right as they stand
    assert far < 0.45  # near their objects (the largest shift over 40 tables, made room for others)
    # The layout moves with the objects; without positions it is laid out around the middle.
    names = ["005_tomato_soup_can", "005_tomato_soup_can", "009_gelatin_box"]
    left = tidy_layout(names, TABLE, style, at=[[0.55, 0.3], [0.6, 0.25], [0.7, -0.3]])
    right = tidy_layout(names, TABLE, style, at=[[0.55, -0.3], [0.6, -0.25], [0.7, 0.3]])
    assert left[0, 1] > 0.1 and right[0, 1] < -0.1 and left[2, 1] < -0.1 and right[2, 1] > 0.1
    assert tidy_layout(names, TABLE, style).shape == (3, 3)


def test_in_place_goals_follow_the_settled_scene():
    from fetch_tidy.envs import FetchTidyEnv

    env = FetchTidyEnv(object_set="proxy", tidy_style=TidyStyle(arrangement="in_place"), control="joint")
    try:
        env.reset(seed=3)
        at = np.array([env.data.qpos[a : a + 2] for a in env.scene.slot_qpos[: len(env.object_names)]])
        np.testing.assert_allclose(env.goal_poses, tidy_layout(env.object_names, TABLE, env.config.tidy_style, at))
    finally:
        env.close()


def test_the_rule_imaginer_refuses_a_style_that_reads_the_scene(tmp_path):
    from fetch_tidy.errors import ConfigError
    from fetch_tidy.imagine.rule_based import RuleImaginer

    with pytest.raises(ConfigError, match="where they stand"):
        RuleImaginer(lambda names, style: None, weights=tmp_path, style="in_place")
