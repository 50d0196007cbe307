"""The rule-free tidiness judge: tidy layouts of any style pass, and each kind of mess fails it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fetch_tidy.judges.tidiness import judge_tidiness
from fetch_tidy.scene.table import Table
from fetch_tidy.scene.tidy import TidyStyle, tidy_layout

TABLE = Table()
NAMES = ["003_cracker_box", "005_tomato_soup_can", "005_tomato_soup_can", "009_gelatin_box", "009_gelatin_box"]


_poses = TABLE.standing


@pytest.mark.parametrize("style", ["rows", "columns"])
def test_canonical_layouts_of_every_grouped_style_are_tidy(style):
    goals = tidy_layout(NAMES, TABLE, TidyStyle(arrangement=style))
    v = judge_tidiness(NAMES, _poses(goals), TABLE)
    assert v.tidy, v.reasons


# in_place is left out: a group stands where its objects are, so a table of many lone objects
# stands in more lines than the judge allows (8 % of its validation layouts).
@pytest.mark.parametrize("style", ["rows", "columns", "size"])
def test_every_ordered_style_lays_random_tables_out_tidy(style):
    from fetch_tidy.envs.config import DEFAULT_OBJECTS
    from fetch_tidy.scene.messy import sample_classes

    rng = np.random.default_rng(5)
    tidy_style = TidyStyle(arrangement=style)
    for _ in range(60):
        names = sample_classes(rng, DEFAULT_OBJECTS, int(rng.integers(4, 9)), TABLE, tidy_style)
        v = judge_tidiness(names, _poses(tidy_layout(names, TABLE, tidy_style)), TABLE)
        assert v.tidy, (names, v.reasons)


def test_a_layout_no_rule_makes_but_grouped_and_in_lines_is_tidy():
    # The groups in reverse catalogue order and shifted 5 cm: not the env's goal, still tidy.
    goals = tidy_layout(NAMES, TABLE)
    flipped = goals.copy()
    flipped[:, 1] = 2 * goals[:, 1].mean() - goals[:, 1] + 0.05
    assert judge_tidiness(NAMES, _poses(flipped), TABLE).tidy


def test_each_kind_of_mess_is_named():
    goals = tidy_layout(NAMES, TABLE)
    turned = goals.copy()
    turned[0, 2] += math.radians(30)
    assert "turned" in " ".join(judge_tidiness(NAMES, _poses(turned), TABLE).reasons)
    split = goals.copy()
    split[1, :2] = (goals[:, 0].max() + 0.15, goals[:, 1].min())  # one can far from the other
    assert "2 groups" in " ".join(judge_tidiness(NAMES, _poses(split), TABLE).reasons)
    between = goals.copy()
    between[[2, 3]] = goals[[3, 2]]  # a gelatin box between the cans, a can between the boxes
    between[:, 2] = goals[:, 2]
    reasons = " ".join(judge_tidiness(NAMES, _poses(between), TABLE).reasons)
    assert "tomato_soup_can stand in 2 groups" in reasons and "gelatin_box stand in 2 groups" in reasons
    stacked = goals.copy()
    stacked[4, :2] = goals[3, :2] + 0.01
    assert "overlap" in " ".join(judge_tidiness(NAMES, _poses(stacked), TABLE).reasons)
    off = _poses(goals)
    off[0, 2] -= 0.3
    assert "not on the table" in " ".join(judge_tidiness(NAMES, off, TABLE).reasons)


def test_scattered_objects_are_not_tidy():
    rng = np.random.default_rng(0)
    tidy = 0
    for _ in range(20):
        pts = np.column_stack(
            [rng.uniform(*TABLE.x_range, 5), rng.uniform(-0.3, 0.3, 5), rng.uniform(-math.pi, math.pi, 5)]
        )
        tidy += judge_tidiness(NAMES, _poses(pts), TABLE).tidy
    assert tidy <= 1


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="one pose per object"):
        judge_tidiness(NAMES, np.zeros((2, 7)), TABLE)
