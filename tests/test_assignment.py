"""Class-wise matching: least summed distance within each class, never across classes."""

from __future__ import annotations

import itertools

import numpy as np

from fetch_tidy.assignment import match_within_classes


def test_matches_stay_within_their_class_and_minimise_the_summed_distance():
    rng = np.random.default_rng(4)
    names_a = ["a", "b", "a", "a", "b"]
    names_b = ["b", "a", "a", "a", "c"]
    pa, pb = rng.uniform(size=(5, 2)), rng.uniform(size=(5, 2))
    matches = match_within_classes(names_a, pa, names_b, pb)
    assert all(names_a[m.i] == names_b[m.j] for m in matches)
    matched = sorted(m.i for m in matches)  # one "b" of the first list has no partner; "c" none at all
    assert len(matched) == 4 and {0, 2, 3} <= set(matched) and len({1, 4} & set(matched)) == 1
    a_idx, b_idx = [0, 2, 3], [1, 2, 3]
    best = min(
        sum(np.linalg.norm(pa[i] - pb[j]) for i, j in zip(a_idx, perm, strict=True))
        for perm in itertools.permutations(b_idx)
    )
    got = sum(m.distance for m in matches if names_a[m.i] == "a")
    assert np.isclose(got, best)


def test_empty_sides_match_nothing():
    assert match_within_classes([], np.zeros((0, 2)), ["a"], [[0.0, 0.0]]) == []
    assert match_within_classes(["a"], [[0.0, 0.0]], [], []) == []


def test_the_oracle_trades_goals_between_alike_objects_only():
    """Two soup cans whose given goals are each other's places swap them (nothing to move); the
    gelatin box keeps its own goal though a can's would be nearer."""
    from fetch_tidy.agents.privileged import GroundTruth

    names = ["005_tomato_soup_can", "009_gelatin_box", "005_tomato_soup_can"]
    poses = np.array([[0.5, 0.1, 0.42, 1, 0, 0, 0], [0.5, -0.1, 0.42, 1, 0, 0, 0], [0.5, -0.2, 0.42, 1, 0, 0, 0]])
    goals = [(0.5, -0.2, 0.0), (0.7, 0.3, 0.0), (0.5, 0.1, 0.0)]
    truth = GroundTruth(names, lambda: poses, goals, scene=None, config=None)  # type: ignore[arg-type]
    assert truth.nearest_goals() == [goals[2], goals[1], goals[0]]
