"""What a perceiving agent believes of the table: its camera's images and the poses it keeps up to date from them."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from fetch_tidy.agents.skills.move_record import MoveReport, Sighting
from fetch_tidy.agents.skills.pick_place import PickPlace
from fetch_tidy.agents.skills.robot import Robot
from fetch_tidy.assignment import match_within_classes
from fetch_tidy.geometry import quat_yaw, yaw_quat
from fetch_tidy.perception.camera import Camera
from fetch_tidy.perception.estimators import TableReading
from fetch_tidy.perception.geometric import ObjectEstimate
from fetch_tidy.scene.catalog import object_info

#: A resting object's estimate updates the belief only when at most this share of its silhouette is hidden.
MAX_HIDDEN = 0.05
#: A fresh estimate within the gate moves a resting object's belief only when its fit (IoU) is at
#: most this much below the best fit of that object since a move last touched it: an object no
#: move touched stays where it stood, and a look that fits it clearly worse than earlier looks did
#: (the arm's edge or shadow over its blob) is no evidence that it moved.
MAX_FIT_DROP = 0.05
#: The held object's estimate corrects its heading only within this distance of the tracked pose, metres.
HELD_GATE = 0.02


@dataclass
class Eyes:
    """The agent's camera in one episode: its images, its calibration, the table reader on them."""

    robot: Robot
    camera: str
    size: tuple[int, int]
    depth_size: tuple[int, int] | None  # None: RGB only
    cam: Camera
    reader: TableReading

    def seen_at(self, names: Sequence[str], xy: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """(N, 2) pixels of the RGB image where objects ``names`` standing at table points ``xy``
        ((N, 2) metres) show their middle (half their height up), kept inside the image."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        if not len(xy):
            return np.zeros((0, 2))
        z = [self.reader.table.height + object_info(n).height / 2 for n in names]
        w, h = self.size
        return np.clip(self.cam.project(np.column_stack([xy, z])), 0, [w - 1, h - 1])

    def look(self) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32] | None]:
        """An RGB image and, with depth, a depth image."""
        w, h = self.size
        rgb = np.asarray(self.robot.images(self.camera, w, h, ("rgb",))["rgb"])
        if self.depth_size is None:
            return rgb, None
        dw, dh = self.depth_size
        return rgb, self.robot.images(self.camera, dw, dh, ("depth",))["depth"]


class BeliefTracker:
    """The believed poses of the episode's objects, kept up to date from the camera.

    Objects the arm hides keep their last pose; the held object follows the hand; an object a
    move lost (dropped, pushed) is found again by the next look that sees one of its class
    standing; one seen lying down stays lost, believed where it lies (:attr:`lying`).

    Args:
        eyes: the camera and its table reader.
        names / initial: the believed class and (x, y, yaw) of each object.
        counts: objects per class known to be on the table (blobs are re-counted toward them).
        z: the table top's height.
        config: the agent's settings it reads ``track_gate``, ``min_iou`` and ``depth`` from
            (:class:`~fetch_tidy.agents.imagined.ImaginedConfig`).
    """

    def __init__(
        self,
        eyes: Eyes,
        names: list[str],
        initial: npt.NDArray[np.float64],
        counts: dict[str, int],
        z: float,
        config: Any,
    ) -> None:
        self.eyes, self.names, self.counts, self.z, self.config = eyes, names, counts, z, config
        self.belief = np.array([[x, y, z, *yaw_quat(yaw)] for x, y, yaw in initial])
        self.lost = np.zeros(len(names), bool)
        #: Lost objects last seen lying down (a box a slip tipped onto its side): not graspable.
        self.lying = np.zeros(len(names), bool)
        #: The best fit (IoU) of each object's estimates since a move last touched it (0: none yet).
        self.fit = np.zeros(len(names))
        self.skill: PickPlace | None = None  # set once the skill is built (it asks for poses)

    def perceive(self) -> npt.NDArray[np.float64]:
        """The believed poses (n, 7), after a fresh look."""
        cfg, reader = self.config, self.eyes.reader
        held = None if self.skill is None else self.skill.holding
        if held is None:
            seen = reader.read(*self.eyes.look(), self.counts)[1]
            _update(self.belief, self.lost, self.fit, self.names, seen, self.z, cfg.track_gate, cfg.min_iou)
            self._see_lying(seen)
            return self.belief.copy()
        # The object in the hand: where the grasp put it, turned as the camera sees it from
        # above (the top-down map keeps its footprint while it is lifted). Without depth the
        # skill tracks it from the grasp alone (track_held), so there is nothing to look at.
        out = self.belief.copy()
        if cfg.depth:
            assert self.skill is not None
            tracked = self.skill.held_pose()
            assert tracked is not None
            out[held] = tracked
            seen = reader.read(*self.eyes.look(), self.counts, resting=False)[1]
            _see_held(out, held, self.names[held], seen, HELD_GATE, cfg.min_iou)
        return out

    def _see_lying(self, seen: list[ObjectEstimate]) -> None:
        """Objects still lost after a look, matched to the objects of their class it saw lying
        down (least summed distance): believed where they lie (so that paths keep clear of them),
        marked :attr:`lying`; the others not lying."""
        down = [e for e in seen if not e.standing]
        idx = np.flatnonzero(self.lost)
        self.lying[:] = False
        names = [self.names[i] for i in idx]
        for m in match_within_classes(names, self.belief[idx, :2], [e.name for e in down], [e.pose[:2] for e in down]):
            i, (x, y, yaw) = int(idx[m.i]), down[m.j].pose
            self.belief[i] = (x, y, self.z, *yaw_quat(float(yaw)))
            self.lying[i] = True

    def look_for(self, slot: int) -> Sighting:
        """Look for the object in ``slot``, which a failed try may have moved any distance: what
        the look found (until one finds it standing, it stays lost)."""
        self.lost[slot] = True
        self.fit[slot] = 0.0
        self.perceive()
        if not self.lost[slot]:
            return Sighting.SEEN
        return Sighting.LYING if self.lying[slot] else Sighting.NOT_SEEN

    def after_move(self, result: MoveReport) -> None:
        """A placed object is believed at its target; one a failed move touched is lost until seen."""
        if result.placed:
            x, y, yaw = result.target
            self.belief[result.slot] = (x, y, self.z, *yaw_quat(yaw))
        elif result.executed:
            self.lost[result.slot] = True  # it may have fallen anywhere: the next look finds it
        if result.executed:
            self.fit[result.slot] = 0.0  # it was moved: earlier fits say nothing of where it is now


def _update(
    belief: npt.NDArray[np.float64],
    lost: npt.NDArray[np.bool_],
    fit: npt.NDArray[np.float64],
    names: list[str],
    seen: list[ObjectEstimate],
    z: float,
    gate: float,
    min_iou: float,
) -> None:
    """Move believed poses to fresh estimates of their class (least summed distance); an estimate
    farther than ``gate`` from its match, or fitting more than :data:`MAX_FIT_DROP` worse than the
    object's best fit in ``fit`` (kept up to date here), updates only a lost object."""
    # Only objects seen whole: the arm hiding part of one leaves a fit that matches what is seen.
    est = [e for e in seen if e.standing and e.iou >= min_iou and e.hidden <= MAX_HIDDEN]
    points = np.array([e.pose[:2] for e in est]).reshape(-1, 2)
    for m in match_within_classes(names, belief[:, :2], [e.name for e in est], points):
        e = est[m.j]
        if lost[m.i] or (m.distance <= gate and e.iou >= fit[m.i] - MAX_FIT_DROP):
            x, y, yaw = e.pose
            belief[m.i] = (x, y, z, *yaw_quat(float(yaw)))
            fit[m.i] = e.iou if lost[m.i] else max(fit[m.i], e.iou)
            lost[m.i] = False


def _see_held(
    poses: npt.NDArray[np.float64], held: int, name: str, seen: list[ObjectEstimate], gate: float, min_iou: float
) -> None:
    """Correct the heading of the held object with the estimate of its class nearest to it (within
    ``gate``, a good fit), the half turn nearest the tracked heading. Only the heading: seen from
    above, the hand hides much of what it holds, and the position is better known from the grasp."""
    if object_info(name).symmetric:
        return
    near = [e for e in seen if e.name == name and e.iou >= min_iou]
    if not near:
        return
    e = min(near, key=lambda e: float(np.linalg.norm(e.pose[:2] - poses[held, :2])))
    if np.linalg.norm(e.pose[:2] - poses[held, :2]) > gate:
        return
    yaw0 = quat_yaw(poses[held, 3:])
    yaw = float(e.pose[2]) + np.pi * round((yaw0 - float(e.pose[2])) / np.pi)
    poses[held, 3:] = yaw_quat(yaw)
