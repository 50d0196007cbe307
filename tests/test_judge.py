"""The arrangement judge on hand-made final scenes: one tidy table, and one failure of each kind."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fetch_tidy.geometry import yaw_quat
from fetch_tidy.judges.arrangement import judge_arrangement
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import tidy_layout

TABLE = Table()
NAMES = ["003_cracker_box", "005_tomato_soup_can", "009_gelatin_box"]
GOALS = tidy_layout(NAMES, TABLE)


def _poses(goals=GOALS, z=TABLE.height):
    return np.array([[x, y, z, *yaw_quat(yaw)] for x, y, yaw in goals])


def test_a_tidy_table_succeeds():
    poses = _poses()
    poses[0, :2] += (0.02, -0.015)  # 2.5 cm off: inside the 3 cm tolerance
    v = judge_arrangement(NAMES, poses, GOALS, TABLE)
    assert v.success and v.placement_rate == 1.0 and not v.overlaps


def test_position_off_by_more_than_3_cm_fails():
    poses = _poses()
    poses[2, 0] += 0.031
    v = judge_arrangement(NAMES, poses, GOALS, TABLE)
    assert not v.success and [o.placed for o in v.objects] == [True, True, False]
    assert v.objects[2].position_error == pytest.approx(0.031)


def test_yaw_counts_for_boxes_and_not_for_cans():
    goals = GOALS.copy()
    turned = goals.copy()
    turned[0, 2] += math.radians(20)  # cracker box: fails
    turned[1, 2] += math.radians(90)  # soup can: symmetric, fine
    v = judge_arrangement(NAMES, _poses(turned), goals, TABLE)
    assert [o.placed for o in v.objects] == [False, True, True]
    assert v.objects[0].yaw_error_deg == pytest.approx(20.0) and v.objects[1].yaw_error_deg is None
    half = goals.copy()
    half[2, 2] += math.pi  # a box turned half round stands on the same footprint: a mask cannot tell
    assert judge_arrangement(NAMES, _poses(half), goals, TABLE).objects[2].placed
    half[2, 2] += math.radians(20)
    assert judge_arrangement(NAMES, _poses(half), goals, TABLE).objects[2].yaw_error_deg == pytest.approx(20.0)


def test_a_toppled_object_fails():
    poses = _poses()
    poses[1, 3:] = [math.cos(0.3), math.sin(0.3), 0.0, 0.0]  # tilted 0.6 rad about x
    v = judge_arrangement(NAMES, poses, GOALS, TABLE)
    assert not v.objects[1].upright and not v.success


def test_an_object_off_the_table_fails():
    poses = _poses()
    poses[2, 2] = 0.0  # on the floor below its goal
    v = judge_arrangement(NAMES, poses, GOALS, TABLE)
    assert not v.objects[2].on_table and not v.success


def test_overlapping_objects_fail_even_when_each_is_within_tolerance():
    names = ["005_tomato_soup_can", "005_tomato_soup_can"]
    goals = np.array([[0.55, 0.0, 0.0], [0.55, 0.068 + 0.03, 0.0]])
    poses = _poses(goals)
    poses[0, 1] += 0.02
    poses[1, 1] -= 0.02  # each 2 cm off, now 1 cm inside each other
    v = judge_arrangement(names, poses, goals, TABLE)
    assert all(o.placed for o in v.objects) and v.overlaps == [(0, 1)] and not v.success


def test_mismatched_inputs_are_an_error():
    with pytest.raises(ValueError, match="one each"):
        judge_arrangement(NAMES[:2], _poses(), GOALS, TABLE)


def test_objects_of_one_class_may_swap_goals():
    names = ["005_tomato_soup_can", "005_tomato_soup_can", "009_gelatin_box"]
    goals = tidy_layout(names, TABLE)
    swapped = _poses(goals[[1, 0, 2]])
    assert judge_arrangement(names, swapped, goals, TABLE).success
    assert not judge_arrangement(names, swapped, goals, TABLE, interchangeable=False).success
    wrong_class = _poses(goals[[2, 1, 0]])  # a can on the box's spot and back: not alike
    assert not judge_arrangement(names, wrong_class, goals, TABLE).success
