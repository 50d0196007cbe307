"""ImaginedGoalAgent: from a camera image to a tidy table, with no goal from the simulator.

What it uses is what a robot has: images of the calibrated ``top`` camera over the table, its own
joint state, the object models it knows (sizes, for its collision checks and its silhouettes) and
the table plane. It

1. segments the camera image and reads the objects on the table (classes, counts, poses) with the
   geometric estimator (:mod:`fetch_tidy.perception.geometric`);
2. imagines the tidy table from the same image (:mod:`fetch_tidy.imagine`);
3. reads a target pose per object from the imagined goal mask, repairing a goal that holds other
   objects than the table (:mod:`fetch_tidy.perception.matching`);
4. tidies with the motion stack, the same move loop as the oracle (:mod:`fetch_tidy.agents.skills.tidy_loop`),
   looking again with the camera before each decision (objects the arm hides keep their last pose;
   the held object follows the hand).

``initial_poses="simulator"`` is the one privileged variant: object classes and initial poses from
the simulator (the goal still only from the imagined image).
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from fetch_tidy import checks
from fetch_tidy.agents.base import EpisodeReport, PerceptionRecord
from fetch_tidy.agents.estimators import ESTIMATORS, GoalView, TargetReader
from fetch_tidy.agents.imaginers import IMAGINERS, ImaginerRequest, make_imaginer
from fetch_tidy.agents.privileged import GroundTruth
from fetch_tidy.agents.registry import AgentEntry, loop_settings
from fetch_tidy.agents.skills.executor import ArmExecutor
from fetch_tidy.agents.skills.pick_place import MoveReport, PickPlace
from fetch_tidy.agents.skills.robot import Robot, SimRobot
from fetch_tidy.agents.skills.tidy_loop import LoopConfig, run_moves
from fetch_tidy.assignment import match_within_classes
from fetch_tidy.errors import ConfigError
from fetch_tidy.geometry import quat_yaw, yaw_quat
from fetch_tidy.motion.ik import ArmIK
from fetch_tidy.perception.camera import Camera
from fetch_tidy.perception.geometric import ObjectEstimate, model_shapes
from fetch_tidy.perception.matching import GoalTargets, assign_targets
from fetch_tidy.perception.reader import TableReader
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.tidy import STYLES, TidyStyle

#: Goal imaginers the agent can use.
#: How target poses are read from the imagined goal: silhouettes of its mask, or the DOPE-style
#: network on its RGB (belief maps + EPnP).
#: Where the initial object poses come from.
INITIAL_POSES = ("perceived", "simulator")
#: A resting object's estimate updates the belief only when at most this share of its silhouette is hidden.
MAX_HIDDEN = 0.05
#: The held object's estimate corrects its heading only within this distance of the tracked pose, metres.
HELD_GATE = 0.02


@dataclass(frozen=True)
class ImaginedConfig:
    """Settings of :class:`ImaginedGoalAgent`.

    Attributes:
        imaginer: goal imaginer, one of :data:`IMAGINERS` (``rule``: segment, count, draw the tidy
            rule; the learned ones as in :class:`~fetch_tidy.imagine.imaginer.GoalImaginer`).
        estimator: how target poses are read from the imagined goal, one of :data:`ESTIMATORS`
            (``geometric``: the mask's silhouettes; ``dope``: the DOPE-style network on the imagined
            RGB). The table itself is always read by the geometric estimator (``depth`` says how).
        initial_poses: ``perceived`` (camera, the default) or ``simulator`` (privileged variant).
        style: the tidy style asked for (``rows``, ``columns``; ``size`` only with ``rule``).
        weights: folder of model weights (None: the shipped ones).
        camera: the camera it looks through (the models learned the ``top`` camera).
        depth: read the current poses from the camera's depth image (an RGB-D camera, the
            default); False: from the silhouettes of the segmented RGB only.
        depth_size: (width, height) of the depth image.
        track_gate: a fresh estimate updates a believed pose only within this distance, metres
            (farther ones are other objects, or the held one seen in the air).
        min_iou: a fresh estimate counts only when its silhouette fits its blob this well (the arm
            hiding part of an object makes a poor fit).
        loop: the move loop and pick-and-place settings (shared with the oracle agent).
    """

    imaginer: str = "rule"
    estimator: str = "geometric"
    initial_poses: str = "perceived"
    style: str = "rows"
    weights: str | None = None
    camera: str = "top"
    depth: bool = True
    depth_size: tuple[int, int] = (512, 384)
    track_gate: float = 0.08
    min_iou: float = 0.7
    loop: LoopConfig = field(default_factory=LoopConfig)

    def __post_init__(self) -> None:
        for label, value, allowed in (
            ("imaginer", self.imaginer, IMAGINERS.names()),
            ("estimator", self.estimator, ESTIMATORS.names()),
            ("initial_poses", self.initial_poses, INITIAL_POSES),
            ("style", self.style, STYLES.names()),
        ):
            checks.choice(label, value, allowed)
        if self.loop.skill.grasp != "physical":
            raise ConfigError(
                "the imagined-goal agent grasps physically: grasp='attach' welds the simulator's own "
                "object slots, which this agent does not know"
            )


@dataclass
class Imagination:
    """What the agent saw and imagined at the start of an episode (for videos and reports)."""

    rgb: npt.NDArray[np.uint8]
    semantic_mask: npt.NDArray[np.uint8]
    tidy_mask: npt.NDArray[np.uint8]
    tidy_rgb: npt.NDArray[np.uint8]
    names: list[str]
    initial: npt.NDArray[np.float64]
    targets: GoalTargets
    goals: npt.NDArray[np.float64]


class ImaginedGoalAgent:
    """Tidies the table toward a goal it imagines from a camera image.

    Args:
        config: agent settings.
        seed: seed of its motion planner.
    """

    name = "imagined"

    def __init__(self, config: ImaginedConfig | None = None, seed: int = 0) -> None:
        self.config = config or ImaginedConfig()
        self.seed = seed
        self._ik: ArmIK | None = None
        self._imaginer: Any = None
        self._shapes: dict[str, npt.NDArray[np.float64]] | None = None
        self._targets: TargetReader | None = None  # the goal's target reader, kept for later episodes
        #: What the last episode saw and imagined.
        self.last: Imagination | None = None

    # ------------------------------------------------------------ building
    def _build_imaginer(self, robot: Robot) -> Any:
        if self._imaginer is not None:
            return self._imaginer
        cfg, c = self.config, robot.config
        env = {k: getattr(c, k) for k in ("object_set", "ycb_dir", "cache_dir", "texture_size", "mesh_faces", "table")}
        request = ImaginerRequest(cfg.weights, cfg.style, env, view=cfg.camera, max_objects=c.max_objects)
        self._imaginer = make_imaginer(cfg.imaginer, request)
        return self._imaginer

    def close(self) -> None:
        """Free the imaginer (the rule imaginer's drawing env)."""
        if self._imaginer is not None:
            self._imaginer.close()
            self._imaginer = None

    def _eyes(self, robot: Robot, imaginer: Any) -> _Eyes:
        """The camera, its images and the table reader of this episode."""
        cfg = self.config
        w, h = imaginer.size
        cam = robot.camera(cfg.camera, w, h)
        if self._shapes is None:
            self._shapes = model_shapes(robot.scene)  # the object models the robot knows
        dw, dh = cfg.depth_size
        depth_cam = robot.camera(cfg.camera, dw, dh) if cfg.depth else None
        reader = TableReader(
            imaginer.segment_rgb, cam, robot.config.table, imaginer.object_area, self._shapes, depth_cam
        )
        return _Eyes(robot, cfg.camera, (w, h), cfg.depth_size if cfg.depth else None, cam, reader)

    # ------------------------------------------------------------- episode
    def run_episode(
        self,
        env: Any,
        obs: dict[str, Any],
        on_step: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
    ) -> EpisodeReport:
        """Tidy the table of the episode ``env`` was just reset to (``obs`` is not read)."""
        robot = SimRobot(env, on_step)
        truth = GroundTruth.of(env) if self.config.initial_poses == "simulator" else None
        return self.tidy(robot, truth)

    def tidy(self, robot: Robot, truth: GroundTruth | None = None) -> EpisodeReport:
        """Tidy the table ``robot`` stands at, toward the goal it imagines; ``truth`` (the
        ``initial_poses="simulator"`` variant only) gives the object classes and initial poses."""
        cfg = self.config
        table = robot.config.table
        report = EpisodeReport()
        t0 = time.perf_counter()
        imaginer = self._build_imaginer(robot)
        eyes = self._eyes(robot, imaginer)
        rgb, depth = eyes.look()
        t_build = time.perf_counter() - t0
        # 1. the objects on the table
        t1 = time.perf_counter()
        seg, found = eyes.reader.read(rgb, depth)
        if truth is not None:
            names = list(truth.names)
            initial = np.array([(p[0], p[1], quat_yaw(p[3:])) for p in truth.poses()]).reshape(-1, 3)
        else:
            found = found[: robot.config.max_objects]
            names = [e.name for e in found]
            initial = np.array([e.pose for e in found]).reshape(-1, 3)
        t_perceive = time.perf_counter() - t1
        # 2. the imagined goal, 3. a target per object
        t2 = time.perf_counter()
        goal = imaginer.imagine(rgb)
        t_imagine = time.perf_counter() - t2
        counts = dict(Counter(names))
        if self._targets is None:
            self._targets = ESTIMATORS.get(cfg.estimator).make(cfg.weights)
        view = GoalView(goal, imaginer, eyes.cam, eyes.reader.image, table, counts, TidyStyle(arrangement=cfg.style))
        targets = self._targets.read(view)
        goals = assign_targets(names, initial[:, :2], targets)
        no_target = np.isnan(goals).any(axis=1)
        goals[no_target] = initial[no_target]  # nothing to aim for: it stays
        self.last = Imagination(rgb, seg, goal.tidy_mask, goal.tidy_rgb, names, initial, targets, goals)
        report.perception = PerceptionRecord(
            perceived_objects=names,
            initial_poses=np.round(initial, 4).tolist(),
            goal_found=targets.found,
            goal_count_consistent=targets.count_consistent,
            goal_fixes=list(targets.fixes),
            targets=np.round(goals, 4).tolist(),
            objects_without_target=int(no_target.sum()),
            setup_s=round(t_build, 3),
            perception_s=round(t_perceive, 3),
            imagination_s=round(t_imagine, 3),
        )
        if not names:
            report.gave_up = "saw no objects on the table"
            return report
        # 4. tidy, looking again before each decision
        if self._ik is None:
            self._ik = ArmIK()
        tracker = _Tracker(eyes, names, initial, counts, table.height, cfg)
        skill = PickPlace(
            ArmExecutor(robot),
            tracker.perceive,
            names,
            cfg.loop.skill,
            self.seed,
            self._ik,
            scene=robot.scene.believed(names),
            track_held=not cfg.depth,
        )
        tracker.skill = skill
        home = robot.scene.home_qpos[robot.scene.qpos_planning]
        goal_list = [(float(g[0]), float(g[1]), float(g[2])) for g in goals]
        run_moves(skill, names, tracker.perceive, goal_list, table, cfg.loop, home, report, tracker.after_move)
        return report


@dataclass
class _Eyes:
    """The agent's camera in one episode: its images, its calibration, the table reader on them."""

    robot: Robot
    camera: str
    size: tuple[int, int]
    depth_size: tuple[int, int] | None  # None: RGB only
    cam: Camera
    reader: TableReader

    def look(self) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32] | None]:
        """An RGB image and, with depth, a depth image."""
        w, h = self.size
        rgb = np.asarray(self.robot.images(self.camera, w, h, ("rgb",))["rgb"])
        if self.depth_size is None:
            return rgb, None
        dw, dh = self.depth_size
        return rgb, self.robot.images(self.camera, dw, dh, ("depth",))["depth"]


class _Tracker:
    """The believed poses of the episode's objects, kept up to date from the camera.

    Objects the arm hides keep their last pose; the held object follows the hand; an object a
    move lost (dropped, pushed) is found again by the next look.
    """

    def __init__(
        self,
        eyes: _Eyes,
        names: list[str],
        initial: npt.NDArray[np.float64],
        counts: dict[str, int],
        z: float,
        config: ImaginedConfig,
    ) -> None:
        self.eyes, self.names, self.counts, self.z, self.config = eyes, names, counts, z, config
        self.belief = np.array([[x, y, z, *yaw_quat(yaw)] for x, y, yaw in initial])
        self.lost = np.zeros(len(names), bool)
        self.skill: PickPlace | None = None  # set once the skill is built (it asks for poses)

    def perceive(self) -> npt.NDArray[np.float64]:
        """The believed poses (n, 7), after a fresh look."""
        cfg, reader = self.config, self.eyes.reader
        held = None if self.skill is None else self.skill.holding
        if held is None:
            seen = reader.read(*self.eyes.look(), self.counts)[1]
            _update(self.belief, self.lost, self.names, seen, self.z, cfg.track_gate, cfg.min_iou)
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

    def after_move(self, result: MoveReport) -> None:
        """A placed object is believed at its target; one a failed move touched is lost until seen."""
        if result.placed:
            x, y, yaw = result.target
            self.belief[result.slot] = (x, y, self.z, *yaw_quat(yaw))
        elif result.executed:
            self.lost[result.slot] = True  # it may have fallen anywhere: the next look finds it


def _update(
    belief: npt.NDArray[np.float64],
    lost: npt.NDArray[np.bool_],
    names: list[str],
    seen: list[ObjectEstimate],
    z: float,
    gate: float,
    min_iou: float,
) -> None:
    """Move believed poses to fresh estimates of their class (least summed distance); an estimate
    farther than ``gate`` from its match updates only a lost object."""
    # Only objects seen whole: the arm hiding part of one leaves a fit that matches what is seen.
    est = [e for e in seen if e.iou >= min_iou and e.hidden <= MAX_HIDDEN]
    points = np.array([e.pose[:2] for e in est]).reshape(-1, 2)
    for m in match_within_classes(names, belief[:, :2], [e.name for e in est], points):
        if m.distance <= gate or lost[m.i]:
            x, y, yaw = est[m.j].pose
            belief[m.i] = (x, y, z, *yaw_quat(float(yaw)))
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


def _settings(cfg: Any) -> ImaginedConfig:
    """The imagined-goal agent's settings from a benchmark config's fields."""
    return ImaginedConfig(
        imaginer=cfg.imaginer,
        estimator=cfg.estimator,
        initial_poses=cfg.initial_poses,
        style=cfg.style,
        depth=cfg.depth,
        loop=loop_settings(cfg),
    )


def _label(cfg: Any) -> str:
    extra = ", simulator initial poses" if cfg.initial_poses == "simulator" else ""
    return f"imagined ({cfg.imaginer}, {cfg.estimator}, {'depth' if cfg.depth else 'RGB only'}{extra})"


#: Its registration (:data:`fetch_tidy.agents.registry.AGENTS`).
ENTRY = AgentEntry(settings=_settings, make=lambda config, seed: ImaginedGoalAgent(config, seed=seed), label=_label)
