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
from fetch_tidy.agents.privileged import GroundTruth
from fetch_tidy.agents.registry import AgentEntry, AgentOption, loop_settings
from fetch_tidy.agents.skills.belief import BeliefTracker, Eyes
from fetch_tidy.agents.skills.executor import ArmExecutor
from fetch_tidy.agents.skills.pick_place import PickPlace
from fetch_tidy.agents.skills.robot import Robot, SimRobot
from fetch_tidy.agents.skills.tidy_loop import LoopConfig, run_moves
from fetch_tidy.errors import ConfigError
from fetch_tidy.geometry import quat_yaw
from fetch_tidy.imagine.counters import COUNTERS, Centre, held_to
from fetch_tidy.imagine.imaginers import IMAGINERS, ImaginerRequest, make_imaginer
from fetch_tidy.motion.ik import ArmIK
from fetch_tidy.perception.camera import Camera
from fetch_tidy.perception.estimators import ESTIMATORS, TABLE_READERS, GoalView, ReaderRequest, TargetReader
from fetch_tidy.perception.geometric import GeometricEstimator, ObjectEstimate, model_shapes
from fetch_tidy.perception.matching import GoalTargets, assign_targets
from fetch_tidy.scene.builder import MAX_RENDER_SIZE
from fetch_tidy.scene.catalog import OBJECT_NAMES, SEG_FIRST_OBJECT, object_info
from fetch_tidy.scene.tidy import DEFAULT_STYLE, STYLES, TidyStyle

#: Where the initial object poses come from.
INITIAL_POSES = ("perceived", "simulator")


@dataclass(frozen=True)
class ImaginedConfig:
    """Settings of :class:`ImaginedGoalAgent`.

    Attributes:
        imaginer: goal imaginer, one of :data:`IMAGINERS`: ``ours`` (the default: the learned
            arranger, as the other learned ones in :class:`~fetch_tidy.imagine.arranging.ArrangingImaginer`;
            it imagines the styles its weights learned) or ``rule`` (segment, count, draw the env's
            tidy rule: every built-in style).
        estimator: how target poses are read from the imagined goal, one of :data:`ESTIMATORS`
            (``geometric``: the mask's silhouettes; ``dope``: the DOPE-style network on the imagined
            RGB).
        reader: how the objects on the table are read from the camera's images, one of
            :data:`~fetch_tidy.perception.estimators.TABLE_READERS` (``geometric``: model
            silhouettes fitted to the segmentation's blobs, or to the top-down map of the depth
            image; ``depth`` says which).
        initial_poses: ``perceived`` (camera, the default) or ``simulator`` (privileged variant).
        style: the tidy style asked for (``rows``, ``columns``, ``size`` with the shipped weights;
            ``in_place`` only with ``rule``).
        weights: folder of model weights (None: the shipped ones).
        counter: how the imaginer counts the table's objects (``components``: connected
            components split by typical areas, what the closed loop was measured with; ``learned``:
            the instance stage), see :mod:`fetch_tidy.imagine.counters`.
        camera: the camera it looks through (the models learned the ``top`` camera).
        depth: read the current poses from the camera's depth image (an RGB-D camera, the
            default); False: from the silhouettes of the segmented RGB only.
        depth_size: (width, height) of the depth image.
        goal_size: (width, height) of the imagined goal's mask that targets are read from: the rule
            imaginer draws at it, a learned one resizes its class scores to it. At the segmenter's
            128x96 a flat box is some 6 pixels across, too few to tell its heading from a quarter turn.
        track_gate: a fresh estimate updates a believed pose only within this distance, metres
            (farther ones are other objects, or the held one seen in the air).
        min_iou: a fresh estimate counts only when its silhouette fits its blob this well (the arm
            hiding part of an object makes a poor fit).
        loop: the move loop and pick-and-place settings (shared with the oracle agent).
    """

    imaginer: str = "ours"
    estimator: str = "geometric"
    reader: str = "geometric"
    initial_poses: str = "perceived"
    style: str = DEFAULT_STYLE
    weights: str | None = None
    counter: str = "components"
    camera: str = "top"
    depth: bool = True
    depth_size: tuple[int, int] = (512, 384)
    goal_size: tuple[int, int] = (256, 192)
    track_gate: float = 0.08
    min_iou: float = 0.7
    loop: LoopConfig = field(default_factory=LoopConfig)

    def __post_init__(self) -> None:
        for label, value, allowed in (
            ("imaginer", self.imaginer, IMAGINERS.names()),
            ("estimator", self.estimator, ESTIMATORS.names()),
            ("reader", self.reader, TABLE_READERS.names()),
            ("initial_poses", self.initial_poses, INITIAL_POSES),
            ("style", self.style, STYLES.names()),
            ("counter", self.counter, COUNTERS),
        ):
            checks.choice(label, value, allowed)
        checks.size("depth_size", self.depth_size, MAX_RENDER_SIZE)
        checks.size("goal_size", self.goal_size, MAX_RENDER_SIZE)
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
        request = ImaginerRequest(
            cfg.weights,
            cfg.style,
            env,
            view=cfg.camera,
            size=cfg.goal_size,
            max_objects=c.max_objects,
            counter=cfg.counter,
        )
        self._imaginer = make_imaginer(cfg.imaginer, request)
        return self._imaginer

    def close(self) -> None:
        """Free the imaginer (the rule imaginer's drawing env)."""
        if self._imaginer is not None:
            self._imaginer.close()
            self._imaginer = None

    def _eyes(self, robot: Robot, imaginer: Any) -> Eyes:
        """The camera, its images and the table reader of this episode."""
        cfg = self.config
        w, h = imaginer.size
        cam = robot.camera(cfg.camera, w, h)
        if self._shapes is None:
            self._shapes = model_shapes(robot.workspace)  # the object models the robot knows
        dw, dh = cfg.depth_size
        depth_cam = robot.camera(cfg.camera, dw, dh) if cfg.depth else None
        request = ReaderRequest(
            imaginer.segment_rgb, cam, robot.config.table, imaginer.object_area, self._shapes, depth_cam
        )
        reader = TABLE_READERS.get(cfg.reader).make(request)
        return Eyes(robot, cfg.camera, (w, h), cfg.depth_size if cfg.depth else None, cam, reader)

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
        eyes, report.perception = self.aim(robot, truth)
        assert self.last is not None
        names, initial, goals = self.last.names, self.last.initial, self.last.goals
        if not names:
            report.gave_up = "saw no objects on the table"
            return report
        # 4. tidy, looking again before each decision
        if self._ik is None:
            self._ik = ArmIK()
        tracker = BeliefTracker(eyes, names, initial, dict(Counter(names)), table.height, cfg)
        home = robot.arm.home
        skill = PickPlace(
            ArmExecutor(robot),
            tracker.perceive,
            names,
            cfg.loop.skill,
            self.seed,
            self._ik,
            track_held=not cfg.depth,
            look_from=home,
            look_for=tracker.look_for,
        )
        tracker.skill = skill
        goal_list = [(float(g[0]), float(g[1]), float(g[2])) for g in goals]
        run_moves(skill, names, tracker.perceive, goal_list, table, cfg.loop, home, report, tracker.after_move)
        return report

    def aim(self, robot: Robot, truth: GroundTruth | None = None) -> tuple[Eyes, PerceptionRecord]:
        """The first steps of :meth:`tidy`, without moving: read the table, imagine its tidy goal and
        read a target per object. What it saw and imagined is :attr:`last`; returns the episode's
        eyes and the record of what it saw and aimed for (``truth`` as in :meth:`tidy`)."""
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
            found = best_fits(found, robot.config.max_objects)
            names = [e.name for e in found]
            initial = np.array([e.pose for e in found]).reshape(-1, 3)
        t_perceive = time.perf_counter() - t1
        # 2. the imagined goal, 3. a target per object
        return eyes, self._aim(imaginer, eyes, (rgb, seg), names, initial, (t_build, t_perceive))

    def _aim(
        self,
        imaginer: Any,
        eyes: Eyes,
        seen: tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint8]],
        names: list[str],
        initial: npt.NDArray[np.float64],
        times: tuple[float, float],
    ) -> PerceptionRecord:
        """Imagine the tidy table from the image ``seen`` (RGB, its segmentation) and read a target
        (x, y, yaw) per object read on the table (objects with none stay where they are), kept in
        :attr:`last`; the record of what it saw and aimed for (``times``: seconds of setup and
        perception)."""
        cfg = self.config
        rgb, seg = seen
        t2 = time.perf_counter()
        found, count_fixes = self._objects_to_imagine(imaginer, eyes, seg, names, initial)
        goal = imaginer.imagine(rgb, found=found)
        t_imagine = time.perf_counter() - t2
        counts = dict(Counter(names))
        if self._targets is None:
            self._targets = ESTIMATORS.get(cfg.estimator).make(cfg.weights)
        style = TidyStyle(arrangement=cfg.style)
        view = GoalView(goal, imaginer, *self._goal_camera(goal, eyes), eyes.reader.table, counts, style)
        targets = self._targets.read(view)
        goals = assign_targets(names, initial[:, :2], targets)
        no_target = np.isnan(goals).any(axis=1)
        goals[no_target] = initial[no_target]  # nothing to aim for: it stays
        self.last = Imagination(rgb, seg, goal.tidy_mask, goal.tidy_rgb, names, initial, targets, goals)
        record = PerceptionRecord(
            perceived_objects=names,
            initial_poses=np.round(initial, 4).tolist(),
            goal_found=targets.found,
            goal_count_consistent=targets.count_consistent,
            goal_fixes=list(targets.fixes),
            targets=np.round(goals, 4).tolist(),
            objects_without_target=int(no_target.sum()),
            setup_s=round(times[0], 3),
            perception_s=round(times[1], 3),
            imagination_s=round(t_imagine, 3),
            count_fixes=count_fixes,
        )
        return record

    @staticmethod
    def _objects_to_imagine(
        imaginer: Any, eyes: Eyes, seg: npt.NDArray[np.uint8], names: list[str], initial: npt.NDArray[np.float64]
    ) -> tuple[list[Centre], list[str]]:
        """The objects the goal is imagined for: the imaginer's counter's centres in the segmented
        image ``seg``, held to the objects read on the table (``names`` at ``initial``, seen in the
        image at half their height): a blob the counter took for one more object than the reading
        (with depth) confirms would get a place in the goal and shift its neighbours'. With the
        record of what was dropped and added."""
        seen_at = eyes.seen_at(names, initial[:, :2])
        known = [
            (SEG_FIRST_OBJECT + object_info(n).class_id, float(u), float(v))
            for n, (u, v) in zip(names, seen_at, strict=True)
        ]
        found, dropped, added = held_to(imaginer.counter.centres(seg)[0], known)
        fixes = [
            f"dropped {k} {OBJECT_NAMES[c - SEG_FIRST_OBJECT]} the reading did not confirm"
            for c, k in sorted(dropped.items())
        ]
        fixes += [
            f"added {k} {OBJECT_NAMES[c - SEG_FIRST_OBJECT]} the counter missed" for c, k in sorted(added.items())
        ]
        return found, fixes

    def _goal_camera(self, goal: Any, eyes: Eyes) -> tuple[Camera, GeometricEstimator]:
        """The camera the goal is drawn from, at the goal's size, and its geometric estimator."""
        h, w = goal.tidy_mask.shape[-2:]
        if (w, h) == eyes.size:
            return eyes.cam, eyes.reader.image
        return eyes.cam.at_size(w, h), eyes.reader.image.at_size(w, h)


def best_fits(found: list[ObjectEstimate], n: int) -> list[ObjectEstimate]:
    """The ``n`` of ``found`` whose silhouettes fit their blobs best, in their order: where more
    objects are read than the table holds, the extra is a poor fit (a blob counted twice, a few
    mislabelled pixels), not whichever class was read last."""
    keep = sorted(sorted(range(len(found)), key=lambda k: -found[k].iou)[:n])
    return [found[k] for k in keep]


#: The settings of its own the imagined agent declares (``fetch-tidy benchmark --imaginer rule ...``).
OPTIONS = (
    AgentOption("imaginer", "ours", "goal imaginer (default ours)", IMAGINERS.names),
    AgentOption("estimator", "geometric", "pose estimator of the imagined goal (default geometric)", ESTIMATORS.names),
    AgentOption("reader", "geometric", "table reader of the camera's images (default geometric)", TABLE_READERS.names),
    AgentOption(
        "initial_poses",
        "perceived",
        "initial object poses from the camera (default) or the simulator (privileged)",
        INITIAL_POSES,
    ),
    AgentOption("depth", True, "read poses with the depth image (default); --no-depth: from the RGB masks only"),
)


def _settings(cfg: Any) -> ImaginedConfig:
    """The imagined-goal agent's settings from a benchmark config (its style, grasp, planner and options)."""
    return ImaginedConfig(style=cfg.style, loop=loop_settings(cfg), **cfg.options)


def _label(cfg: Any) -> str:
    o = cfg.options
    extra = ", simulator initial poses" if o["initial_poses"] == "simulator" else ""
    reader = "" if o["reader"] == "geometric" else f", {o['reader']} reader"
    return f"imagined ({o['imaginer']}, {o['estimator']}, {'depth' if o['depth'] else 'RGB only'}{reader}{extra})"


#: Its registration (:data:`fetch_tidy.agents.registry.AGENTS`).
ENTRY = AgentEntry(
    settings=_settings,
    make=lambda config, seed: ImaginedGoalAgent(config, seed=seed),
    label=_label,
    options=OPTIONS,
)
