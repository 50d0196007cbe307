"""The belief of a perceiving agent: fresh looks move it only on good evidence; the arm hides what is under it."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from fetch_tidy.agents.skills.belief import MAX_FIT_DROP, BeliefTracker, _update
from fetch_tidy.agents.skills.move_record import Sighting
from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.geometry import yaw_quat
from fetch_tidy.perception.camera import Camera
from fetch_tidy.perception.depth import TableGrid, class_map
from fetch_tidy.perception.geometric import ObjectEstimate
from fetch_tidy.scene.catalog import SEG_FIRST_OBJECT, SEG_ROBOT, SEG_TABLE

BOX = "009_gelatin_box"


def _belief() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    belief = np.array([[0.6, 0.1, 0.4, *yaw_quat(0.0)]])
    return belief, np.zeros(1, bool), np.zeros(1)


def _look(x: float, iou: float) -> list[ObjectEstimate]:
    return [ObjectEstimate(BOX, np.array([x, 0.1, 0.0]), iou, 400)]


def test_a_look_that_fits_clearly_worse_does_not_move_an_untouched_object():
    belief, lost, fit = _belief()
    _update(belief, lost, fit, [BOX], _look(0.601, 0.9), 0.4, 0.08, 0.7)
    assert belief[0, 0] == pytest.approx(0.601) and fit[0] == pytest.approx(0.9)
    # 8 mm away, fitting 0.1 worse than the best look so far: the object stays where it was seen best.
    _update(belief, lost, fit, [BOX], _look(0.609, 0.9 - 2 * MAX_FIT_DROP), 0.4, 0.08, 0.7)
    assert belief[0, 0] == pytest.approx(0.601)
    # A look as good as the best moves it (the object was nudged), and a worse one then is refused again.
    _update(belief, lost, fit, [BOX], _look(0.609, 0.9 - MAX_FIT_DROP / 2), 0.4, 0.08, 0.7)
    assert belief[0, 0] == pytest.approx(0.609) and fit[0] == pytest.approx(0.9)


def test_a_lost_object_takes_any_good_enough_look():
    belief, lost, fit = _belief()
    fit[0], lost[0] = 0.95, True
    _update(belief, lost, fit, [BOX], _look(0.65, 0.75), 0.4, 0.08, 0.7)
    assert belief[0, 0] == pytest.approx(0.65) and not lost[0] and fit[0] == pytest.approx(0.75)


class _Eyes:
    """Eyes whose looks read the estimates queued in ``looks``."""

    def __init__(self, looks: list[list[ObjectEstimate]]) -> None:
        self.looks = looks
        self.reader = self

    def look(self) -> tuple[None, None]:
        return None, None

    def read(self, rgb, depth, counts, resting=True):
        return None, self.looks.pop(0)


def test_looking_for_a_pushed_object_takes_it_however_far_it_went_and_says_when_it_is_gone_or_lying():
    config = SimpleNamespace(track_gate=0.08, min_iou=0.7, depth=True)
    lying = [ObjectEstimate(BOX, np.array([0.70, 0.2, 1.0]), 0.0, 900, standing=False)]
    eyes = _Eyes([_look(0.61, 0.9), _look(0.75, 0.85), [], lying, _look(0.72, 0.9)])
    tracker = BeliefTracker(eyes, [BOX], np.array([[0.6, 0.1, 0.0]]), {BOX: 1}, 0.4, config)
    assert tracker.perceive()[0, 0] == pytest.approx(0.61)
    # 14 cm from its belief, beyond the gate of an ordinary look: a try pushed it there.
    assert tracker.look_for(0) is Sighting.SEEN and tracker.belief[0, 0] == pytest.approx(0.75)
    # A look that does not find it: it stays lost where it was last seen.
    assert tracker.look_for(0) is Sighting.NOT_SEEN and tracker.lost[0]
    assert tracker.belief[0, 0] == pytest.approx(0.75)
    # Seen lying down: still lost (no grasp takes it), believed where it lies.
    assert tracker.look_for(0) is Sighting.LYING and tracker.lost[0]
    assert tracker.belief[0, :2] == pytest.approx([0.70, 0.2])
    # Standing again (a later push): found.
    assert tracker.look_for(0) is Sighting.SEEN and not tracker.lying[0]


@pytest.fixture(scope="module")
def top_view():
    env = FetchTidyEnv(object_set="proxy", control="joint", arm_start="tucked")
    env.reset(seed=0)
    w, h = 160, 120
    cam = Camera.of(env.model, env.data, env.scene.camera_ids["top"], w, h)
    table = env.config.table
    env.close()
    return cam, table


def test_cells_under_the_arm_are_hidden_however_low_it_hovers(top_view):
    """Synthetic depth of the bare table seen from the top camera, with a patch of arm 10 cm above
    it: the table cells the patch covers are hidden (an object there would be only partly seen)."""
    cam, table = top_view
    w, h = cam.size
    R, t = cam.T[:3, :3], cam.T[:3, 3]
    origin, rays = (-t) @ R, cam.pixel_rays @ R  # world point of a pixel at depth d: origin + d * ray

    def depth_to(z: float) -> np.ndarray:
        return (z - origin[2]) / rays[:, 2]

    grid = TableGrid.over(table)
    depth = depth_to(table.height).reshape(h, w)
    mask = np.full((h, w), SEG_TABLE, np.int32)
    arm = np.zeros((h, w), bool)
    arm[h // 3 : h // 2, w // 3 : w // 2] = True
    depth[arm] = depth_to(table.height + 0.10).reshape(h, w)[arm]
    mask[arm] = SEG_ROBOT
    # The table cells behind the arm's pixels (where their rays meet the table top).
    behind = origin + depth_to(table.height)[:, None] * rays
    cells = np.round(grid.project(behind[arm.ravel()])).astype(int)
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < grid.size[0]) & (cells[:, 1] >= 0) & (cells[:, 1] < grid.size[1])
    cells = np.unique(cells[inside], axis=0)
    assert len(cells) > 50
    view = class_map(depth, cam, mask, grid, table.height, class_heights={SEG_FIRST_OBJECT: 0.05})
    classes, hidden = view.classes, view.hidden
    assert not classes.any()
    share = hidden[cells[:, 1], cells[:, 0]].mean()
    assert share > 0.9, share
    assert hidden.mean() < 0.2  # the rest of the table is seen
