"""Task ordering: nothing is placed on a standing object; cycles go through a buffer; done objects stay."""

from __future__ import annotations

import math

import pytest

from fetch_tidy.errors import SceneError
from fetch_tidy.motion.ordering import at_goal, next_move, plan_order
from fetch_tidy.scene.footprint import footprints_overlap
from fetch_tidy.scene.table import Table

TABLE = Table()
SOUP = "005_tomato_soup_can"
GEL = "009_gelatin_box"


def _replay(names, poses, goals):
    """Apply the planned moves and check that no move lands on an object that still stands there."""
    current = list(poses)
    moves = plan_order(names, poses, goals, TABLE)
    for m in moves:
        for j, other in enumerate(current):
            if j != m.index:
                assert not footprints_overlap(names[m.index], m.target, names[j], other), (m, j)
        current[m.index] = m.target
    return moves, current


def test_two_objects_that_swap_places_use_a_buffer():
    names = [SOUP, SOUP]
    a, b = (0.55, 0.0, 0.0), (0.55, 0.1, 0.0)
    moves, final = _replay(names, [a, b], [b, a])
    assert len(moves) == 3 and moves[0].to_buffer
    assert all(at_goal(n, p, g) for n, p, g in zip(names, final, [b, a], strict=True))


def test_a_three_cycle_is_broken_once():
    names = [SOUP, GEL, SOUP]
    spots = [(0.5, -0.12, 0.0), (0.5, 0.0, 0.0), (0.5, 0.12, 0.0)]
    goals = [spots[1], spots[2], spots[0]]
    moves, final = _replay(names, spots, goals)
    assert sum(m.to_buffer for m in moves) == 1 and len(moves) == 4
    assert all(at_goal(n, p, g) for n, p, g in zip(names, final, goals, strict=True))


def test_objects_at_their_goal_are_left_alone_and_free_goals_go_first():
    names = [SOUP, GEL, SOUP]
    poses = [(0.5, 0.0, 0.0), (0.6, 0.3, 0.4), (0.45, -0.25, 0.0)]
    goals = [(0.5, 0.005, 1.0), (0.62, -0.1, 0.0), (0.5, 0.2, 0.0)]  # object 0 is there (a can: yaw ignored)
    moves, _ = _replay(names, poses, goals)
    assert [m.index for m in moves] == [1, 2]  # the farther goal first
    assert next_move(names, goals, goals, TABLE) is None


def test_a_box_turned_too_far_is_not_at_its_goal():
    assert not at_goal(GEL, (0.5, 0.0, math.radians(20)), (0.5, 0.0, 0.0))
    assert at_goal(GEL, (0.5, 0.0, math.radians(5)), (0.5, 0.0, 0.0))


def test_no_buffer_spot_is_an_error():
    tiny = Table(half_size=(0.12, 0.12), center=(0.5, 0.0), work_half_width=0.1)
    names = [SOUP, SOUP]
    a, b = (0.45, 0.0, 0.0), (0.55, 0.0, 0.0)
    with pytest.raises(SceneError, match="buffer"):
        next_move(names, [a, b], [b, a], tiny)


def test_a_goal_crowded_only_by_a_finished_neighbour_is_still_tried():
    """Two gelatin boxes whose goals are 3 cm apart (the tidy gap); the first, placed 1.8 cm off
    toward the second's goal, leaves less than the 1.5 cm clearance. It will not move again, so
    waiting for it is pointless: the second goes anyway (the grasp and place checks judge the
    fingers), and only a neighbour standing on the goal itself stops it."""
    hy = 0.0455
    goals = [(0.6, 0.0, 0.0), (0.6, 2 * hy + 0.03, 0.0)]
    placed = (0.6, 0.018, 0.0)  # at its goal within the 2 cm tolerance
    away = (0.45, -0.3, 0.0)
    move = next_move([GEL, GEL], [placed, away], goals, TABLE)
    assert move is not None and (move.index, move.to_buffer) == (1, False)
    on_it = (0.6, 2 * hy + 0.01, 0.0)  # a finished box standing on the goal itself still stops it
    with pytest.raises(SceneError, match="cannot be moved"):
        next_move([GEL, GEL], [on_it, away], [on_it, goals[1]], TABLE)


def test_a_long_object_with_no_room_at_its_heading_is_set_aside_turned():
    """Two sugar boxes that swap places, long sides across a table 8 cm deep (usable): no buffer
    spot fits one at its own heading, so it is set aside turned a quarter turn."""
    narrow = Table(center=(0.6, 0.0), half_size=(0.07, 0.5))
    names = ["004_sugar_box", "004_sugar_box"]
    a, b = (0.6, -0.2, math.pi / 2), (0.6, 0.2, math.pi / 2)
    moves = plan_order(names, [a, b], [b, a], narrow)
    assert len(moves) == 3 and moves[0].to_buffer, moves
    turned = moves[0].target[2] - math.pi / 2
    assert abs(abs(math.remainder(turned, math.pi)) - math.pi / 2) < 1e-9, moves[0]
    assert not moves[1].to_buffer and not moves[2].to_buffer


def test_a_cycle_with_no_spot_clear_of_every_goal_sets_aside_on_a_pending_goal():
    """Three cans in a row on a strip: A stands on B's and E's goals, B on A's. No spot is clear of
    every goal (the old rule: stuck), but B's move frees A's goal entirely, so B may wait in the
    margin of a goal still pending (its own): B aside, A home, B home, E home."""
    strip = Table(center=(0.6, 0.0), half_size=(0.09, 0.37))
    names = [SOUP, SOUP, SOUP]
    poses = [(0.6, y, 0.0) for y in (0.0, 0.2, -0.24)]
    goals = [(0.6, y, 0.0) for y in (0.2, -0.06, 0.06)]
    moves = plan_order(names, poses, goals, strip)
    assert [(m.index, m.to_buffer) for m in moves] == [(1, True), (0, False), (1, False), (2, False)], moves
    aside = moves[0].target
    assert footprints_overlap(SOUP, aside, SOUP, goals[1], 0.035)  # on B's goal's margin
    assert not footprints_overlap(SOUP, aside, SOUP, goals[0], 0.035)  # clear of the goal it frees
