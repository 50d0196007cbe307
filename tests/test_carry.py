"""The carry judge: a table tidied near where its objects stood, whichever near-equal layout it took."""

from __future__ import annotations

import numpy as np
import pytest

from fetch_tidy.envs.config import DEFAULT_OBJECTS
from fetch_tidy.judges.arrangement import POSITION_TOL, judge_arrangement
from fetch_tidy.judges.carry import CARRY_SLACK, carry, judge_carry
from fetch_tidy.judges.tidiness import judge_tidiness
from fetch_tidy.scene.messy import sample_classes, sample_drop_poses
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import TidyStyle, tidy_layout

TABLE = Table()
IN_PLACE = TidyStyle(arrangement="in_place")


def _scenes(n: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        names = sample_classes(rng, DEFAULT_OBJECTS, int(rng.integers(4, 9)), TABLE, IN_PLACE)
        at = sample_drop_poses(rng, names, TABLE)[:, :2]
        yield names, at, tidy_layout(names, TABLE, IN_PLACE, at=at)


def test_carry_matches_objects_of_one_class_for_the_shortest_total():
    names = ["005_tomato_soup_can", "005_tomato_soup_can", "009_gelatin_box"]
    start = [[0.5, 0.2], [0.5, -0.2], [0.7, 0.0]]
    end = [[0.5, -0.1], [0.5, 0.1], [0.8, 0.0]]  # the cans swap sides: each carried 0.1, not 0.3
    assert carry(names, start, end) == pytest.approx(0.3)
    with pytest.raises(ValueError, match=r"need finite \(x, y, \.\.\.\) of each of the 3 objects"):
        carry(names, start, [[0.5, 0.0]])


def test_the_canonical_in_place_layout_is_tidy_near_where_the_objects_stood():
    for names, at, goals in _scenes(20):
        v = judge_carry(names, at, TABLE.standing(goals), goals, TABLE)
        assert v.near, (names, v.reasons)
        assert v.carry_m == pytest.approx(v.canonical_carry_m)


def test_lines_need_not_line_up_across_classes_but_each_class_stands_in_one():
    # In place, lines stand where their classes stood: the table as a whole may stand in many lines.
    table_lines = class_lines = 0
    for names, _, goals in _scenes(20):
        table_lines += judge_tidiness(names, TABLE.standing(goals), TABLE).tidy
        class_lines += judge_tidiness(names, TABLE.standing(goals), TABLE, lines="class").tidy
    assert class_lines == 20 and table_lines < 20
    names = ["005_tomato_soup_can"] * 3
    bent = [[0.6, 0.0, 0.0], [0.6, 0.07, 0.0], [0.67, 0.07, 0.0]]  # one group, two lines each way
    reasons = judge_tidiness(names, TABLE.standing(bent), TABLE, lines="class").reasons
    assert reasons == ("the tomato_soup_can stand in 2 lines; each class stands in one",)
    with pytest.raises(ValueError, match=r"lines must be one of \('table', 'class'\)"):
        judge_tidiness(names, TABLE.standing(bent), TABLE, lines="rows")  # type: ignore[arg-type]


def test_a_line_laid_at_the_other_free_spot_is_near_where_the_rows_layout_is_not():
    names = ["005_tomato_soup_can", "005_tomato_soup_can", "009_gelatin_box", "009_gelatin_box"]
    at = np.array([[0.55, 0.35], [0.60, 0.30], [0.55, 0.20], [0.60, 0.22]])
    goals = tidy_layout(names, TABLE, IN_PLACE, at=at)
    # The cans' line shifted 6 cm sideways: off the canonical goal, as near where they stood.
    other = goals.copy()
    other[:2, 1] += 0.06
    assert not judge_arrangement(names, TABLE.standing(other), goals, TABLE).success
    v = judge_carry(names, at, TABLE.standing(other), goals, TABLE)
    assert v.near, v.reasons
    assert v.allowed_m == pytest.approx((1 + CARRY_SLACK) * v.canonical_carry_m + 4 * POSITION_TOL)
    # The rows layout of the same objects is tidy, but carries them across the table.
    rows = tidy_layout(names, TABLE)
    assert judge_tidiness(names, TABLE.standing(rows), TABLE).tidy
    far = judge_carry(names, at, TABLE.standing(rows), goals, TABLE)
    assert not far.near and far.carry_m > far.allowed_m
    assert "near where they stood is at most" in far.reasons[-1]


def test_a_table_left_as_it_was_carried_nothing_and_is_not_tidy():
    for names, at, goals in _scenes(5, seed=8):
        left = TABLE.standing(np.column_stack([at, np.full(len(at), 0.7)]))  # turned off the table's axes
        v = judge_carry(names, at, left, goals, TABLE)
        assert v.carry_m == pytest.approx(0.0) and not v.near
        assert any("turned" in r for r in v.reasons)
