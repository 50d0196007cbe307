"""The move loop's bookkeeping, with a skill that only says whether it would move (no physics)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from fetch_tidy.agents.base import EpisodeReport
from fetch_tidy.agents.skills.move_record import MoveReport
from fetch_tidy.agents.skills.tidy_loop import LoopConfig, run_moves
from fetch_tidy.geometry import yaw_quat
from fetch_tidy.scene.table import Table


class RefusingSkill:
    """Refuses every move (no free grasp), naming the other object as the one in the way."""

    def __init__(self, n: int, limit: int = 500) -> None:
        self.n, self.limit, self.calls = n, limit, 0
        self.executor = SimpleNamespace(steps=0, dt=0.002, step_time=0.0)

    def move(self, index: int, target: tuple[float, float, float]) -> MoveReport:
        self.calls += 1
        if self.calls > self.limit:
            raise AssertionError(f"{self.calls} moves asked for without the table changing: the loop does not end")
        others = tuple(j for j in range(self.n) if j != index)
        return MoveReport(index, "004_sugar_box", target, reason="no collision-free top-down grasp", blocked_by=others)


def test_objects_whose_moves_are_all_refused_end_the_loop_with_the_cause():
    """Two boxes each in the way of the other's grasp, and no move the robot can make: the loop
    stops (asking for each refused move once, a buffer move included) and says why."""
    table = Table()
    starts = [(0.60, 0.0, 0.0), (0.60, 0.09, 0.0)]
    goals = [(0.55, -0.25, 0.0), (0.55, 0.25, 0.0)]
    poses = np.array([[x, y, table.height, *yaw_quat(yaw)] for x, y, yaw in starts])
    skill = RefusingSkill(2)
    report = EpisodeReport()
    config = LoopConfig(retract=False)
    run_moves(skill, ["004_sugar_box"] * 2, lambda: poses, goals, table, config, np.zeros(7), report)  # type: ignore[arg-type]
    assert report.gave_up.startswith("no grasp or place pose free for 2 object(s)"), report.gave_up
    asked = [(m.slot, m.target) for m in report.moves]
    assert len(asked) == len(set(asked)), asked  # no refused move asked for twice
    assert any(m.to_buffer for m in report.moves)  # clearing the way was tried
