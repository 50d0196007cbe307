"""Matching two lists of objects within each class: the assignment of least summed distance (Hungarian)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment


class Match(NamedTuple):
    """Item ``i`` of the first list matched to item ``j`` of the second, ``distance`` apart."""

    i: int
    j: int
    distance: float


def match_within_classes(
    names_a: Sequence[object], points_a: npt.ArrayLike, names_b: Sequence[object], points_b: npt.ArrayLike
) -> list[Match]:
    """Match items of one class to items of the same class, least summed Euclidean distance per class.

    Objects of one class are alike, so only positions decide. Classes are visited in sorted
    order, so the result does not depend on hashing; a class with more items on one side leaves
    the extra ones unmatched.

    Args:
        names_a / names_b: class of each item (names or ids).
        points_a / points_b: (len(names_a), d) and (len(names_b), d) positions.
    """
    if not len(names_a) or not len(names_b):
        return []
    a = np.asarray(points_a, dtype=np.float64).reshape(len(names_a), -1)
    b = np.asarray(points_b, dtype=np.float64).reshape(len(names_b), -1)
    out: list[Match] = []
    for name in sorted(set(names_a) & set(names_b), key=str):
        ia = [i for i, n in enumerate(names_a) if n == name]
        ib = [j for j, n in enumerate(names_b) if n == name]
        cost = np.linalg.norm(a[ia][:, None] - b[ib][None], axis=-1)
        rows, cols = linear_sum_assignment(cost)
        out += [Match(ia[r], ib[c], float(cost[r, c])) for r, c in zip(rows, cols, strict=True)]
    return out
