"""The carry judge: is a table tidied near where its objects stood?

A style whose layout reads the scene (``in_place``: each class's line as near as there is room to
where its objects stand, :func:`fetch_tidy.scene.tidy.place_groups`) asks for a short carry. Its
canonical goal is one rule's choice among layouts of nearly the same carry: a line that would meet
another goes to the nearest free spot, and which spot that is flips when the objects' positions
move by a few millimetres (``studies/in_place_sensitivity.py``). The arrangement judge
(:mod:`fetch_tidy.judges.arrangement`) holds a table to that one choice; this judge holds it to what the style
asks. A final table is *tidy near where it stood* when

* it is tidy by the rule-free judge, each class in one line (:func:`~fetch_tidy.judges.tidiness.judge_tidiness`
  with ``lines="class"``: lines of different classes need not line up), and
* its carry, the least summed horizontal distance from where the objects stood to where they
  stand (objects of one class are alike, so they are matched as the arrangement judge matches
  them), is at most ``1 + CARRY_SLACK`` times the canonical layout's carry plus the arrangement
  judge's position tolerance per object.

:data:`CARRY_SLACK` was chosen on validation scenes: every layout the rule gives from positions
off by 2-5 mm that moves some object past the position tolerance carries within it
(``studies/in_place_sensitivity.py``, in ``benchmarks/RESULTS.md``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fetch_tidy.assignment import match_within_classes
from fetch_tidy.judges.arrangement import POSITION_TOL
from fetch_tidy.judges.tidiness import judge_tidiness
from fetch_tidy.scene.table import Table

#: How much farther than the canonical layout a table tidied in place may carry, as a share.
CARRY_SLACK = 0.2


@dataclass(frozen=True)
class CarryVerdict:
    """The carry judge's verdict.

    Attributes:
        near: tidy (each class in one line) and carried no farther than ``allowed_m``.
        carry_m / canonical_carry_m: the final table's carry and the canonical layout's, metres.
        allowed_m: the most carry that counts as near.
        reasons: why not, empty when ``near``.
    """

    near: bool
    carry_m: float
    canonical_carry_m: float
    allowed_m: float
    reasons: tuple[str, ...]


def carry(names: Sequence[str], start: npt.ArrayLike, end: npt.ArrayLike) -> float:
    """Least summed horizontal distance (metres) taking objects ``names`` from ``start`` to ``end``
    ((n, >=2) each, x and y first), objects of one class interchangeable."""
    a = _xy(names, start, "start")
    b = _xy(names, end, "end")
    return float(sum(m.distance for m in match_within_classes(names, a, names, b)))


def judge_carry(
    names: Sequence[str], start: npt.ArrayLike, final: npt.ArrayLike, goals: npt.ArrayLike, table: Table
) -> CarryVerdict:
    """Judge a final table ``final`` ((n, 7) poses) of objects that stood at ``start`` ((n, >=2))
    against the canonical layout ``goals`` ((n, 3): x, y, yaw)."""
    moved, canonical = carry(names, start, final), carry(names, start, goals)
    allowed = (1.0 + CARRY_SLACK) * canonical + POSITION_TOL * len(names)
    reasons = list(judge_tidiness(names, final, table, lines="class").reasons)
    if moved > allowed:
        reasons.append(
            f"carried {100 * moved:.0f} cm in all; near where they stood is at most {100 * allowed:.0f} cm "
            f"(the canonical layout's {100 * canonical:.0f} cm, {100 * CARRY_SLACK:.0f} % more and "
            f"{100 * POSITION_TOL:.0f} cm per object)"
        )
    return CarryVerdict(not reasons, moved, canonical, allowed, tuple(reasons))


def _xy(names: Sequence[str], points: npt.ArrayLike, what: str) -> npt.NDArray[np.float64]:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[0] != len(names) or p.shape[1] < 2 or not np.isfinite(p[:, :2]).all():
        raise ValueError(f"{what}: need finite (x, y, ...) of each of the {len(names)} objects; got shape {p.shape}")
    return p[:, :2]
