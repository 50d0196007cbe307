"""The move loop's bookkeeping, with a skill that only says whether it would move (no physics)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from fetch_tidy.agents.base import EpisodeReport
from fetch_tidy.agents.skills.move_record import MoveReport, Sighting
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


class BoxedInSkill:
    """Moves objects where it is asked (the poses change at once), except object 0 while another
    object stands within ``reach`` of it: that move is refused, naming those objects."""

    def __init__(self, poses: np.ndarray, reach: float = 0.13) -> None:
        self.poses, self.reach = poses, reach
        self.executor = SimpleNamespace(steps=0, dt=0.002, step_time=0.0)

    def move(self, index: int, target: tuple[float, float, float]) -> MoveReport:
        near = np.linalg.norm(self.poses[:, :2] - self.poses[0, :2], axis=1) < self.reach
        near[0] = False
        if index == 0 and near.any():
            blockers = tuple(int(j) for j in np.flatnonzero(near))
            return MoveReport(
                index, "008_pudding_box", target, reason="no collision-free top-down grasp", blocked_by=blockers
            )
        x, y, yaw = target
        self.poses[index] = [x, y, self.poses[index, 2], *yaw_quat(yaw)]
        return MoveReport(index, "004_sugar_box", target, placed=True, executed=True)


def test_blockers_taken_aside_stay_aside_until_the_object_they_block_has_moved():
    """A flat box between two boxes already at their goals, each in the way of its grasp: the loop
    takes one aside, then the other (the first stays aside while the box still waits), moves the
    box, and brings both back: two moves each, everything at its goal, nothing given up."""
    table = Table()
    names = ["008_pudding_box", "004_sugar_box", "004_sugar_box"]
    goals = [(0.59, -0.20, 0.0), (0.59, 0.25, 0.0), (0.59, 0.37, 0.0)]
    starts = [(0.50, 0.32, 0.0), goals[1], goals[2]]
    poses = np.array([[x, y, table.height, *yaw_quat(yaw)] for x, y, yaw in starts])
    skill = BoxedInSkill(poses)
    report = EpisodeReport()
    run_moves(skill, names, lambda: skill.poses.copy(), goals, table, LoopConfig(retract=False), np.zeros(7), report)  # type: ignore[arg-type]
    executed = [m.slot for m in report.moves if m.executed]
    assert sorted(executed) == [0, 1, 1, 2, 2], [(m.slot, m.to_buffer, m.target) for m in report.moves]
    assert np.allclose(skill.poses[:, :2], np.array(goals)[:, :2])
    assert not report.gave_up, report.gave_up


def test_objects_lost_from_view_or_lying_down_end_the_loop_saying_so():
    """The skill refuses every move of the first box (not seen since a failed try) and of the
    second (seen lying on its side) and places the third: the loop ends, and the episode says why
    the first two were left."""
    table = Table()
    goals = [(0.55, -0.25, 0.0), (0.55, 0.25, 0.0), (0.70, 0.25, 0.0)]
    poses = np.array([[x, y, table.height, *yaw_quat(0.0)] for x, y in [(0.60, 0.0), (0.70, -0.1), (0.70, 0.1)]])

    class Skill(RefusingSkill):
        def move(self, index: int, target: tuple[float, float, float]) -> MoveReport:
            self.calls += 1
            assert self.calls < self.limit, "the loop does not end"
            if index < 2:
                why = (Sighting.NOT_SEEN, Sighting.LYING)[index]
                return MoveReport(index, "004_sugar_box", target, reason=why.value)
            poses[index, :2] = target[:2]
            return MoveReport(index, "004_sugar_box", target, placed=True, executed=True)

    report, config = EpisodeReport(), LoopConfig(retract=False)
    run_moves(Skill(3), ["004_sugar_box"] * 3, lambda: poses, goals, table, config, np.zeros(7), report)  # type: ignore[arg-type]
    lost = f"1 object(s) {Sighting.NOT_SEEN.value}; 1 object(s) {Sighting.LYING.value}"
    assert report.gave_up == lost, report.gave_up
    assert any(m.placed and m.slot == 2 for m in report.moves)
