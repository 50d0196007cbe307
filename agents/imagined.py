"""ImaginedGoalAgent: from a camera image to a tidy table, with no goal from the simulator.

What it uses is what a robot has: images of the calibrated ``top`` camera over the table, its own
joint state, the object models it knows (sizes, for its collision checks and its silhouettes) and
the table plane. It

1. segments the camera image and reads the objects on the table (classes, counts, poses) with the
   geometric estimator (:mod:`fetch_tidy.perception.geometric`);
2. imagines the tidy table from the same image (:mod:`fetch_tidy.imagine`);
3. reads a target pose per object from the imagined goal mask, repairing a goal that holds other
   objects than the table (:mod:`fetch_tidy.perception.matching`);
4. tidies with the motion stack, the same move loop as the oracle (:mod:`fetch_tidy.agents.tidy_loop`),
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
from fetch_tidy.agents.base import EpisodeReport
from fetch_tidy.agents.estimators import ESTIMATORS, GoalView, TargetReader
from fetch_tidy.agents.executor import ArmExecutor
from fetch_tidy.agents.imaginers import IMAGINERS, ImaginerRequest, make_imaginer
from fetch_tidy.agents.pick_place import MoveReport, PickPlace
from fetch_tidy.agents.registry import AgentEntry, loop_settings
from fetch_tidy.agents.tidy_loop import LoopConfig, run_moves
from fetch_tidy.assignment import match_within_classes
from fetch_tidy.errors import ConfigError
from fetch_tidy.geometry import quat_yaw, yaw_quat
from fetch_tidy.motion.ik import ArmIK
from fetch_tidy.perception.camera import Camera
from fetch_tidy.perception.geometric import ObjectEstimate, model_shapes
from fetch_tidy.perception.matching import GoalTargets, assign_targets
from fetch_tidy.perception.reader import TableReader
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.tidy import ARRANGEMENTS, TidyStyle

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
            ("style", self.style, ARRANGEMENTS),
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
    def _build_imaginer(self, core: Any) -> Any:
        if self._imaginer is not None:
            return self._imaginer
        cfg, c = self.config, core.config
        env = {k: getattr(c, k) for k in ("object_set", "ycb_dir", "cache_dir", "texture_size", "mesh_faces", "table")}
        request = ImaginerRequest(cfg.weights, cfg.style, env, view=cfg.camera, max_objects=c.max_objects)
        self._imaginer = make_imaginer(cfg.imaginer, request)
        return self._imaginer

    def close(self) -> None:
        """Free the imaginer (the rule imaginer's drawing env)."""
        if self._imaginer is not None:
            self._imaginer.close()
            self._imaginer = None

    # ------------------------------------------------------------- episode
    def run_episode(
        self,
        env: Any,
        obs: dict[str, Any],
        on_step: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
    ) -> EpisodeReport:
        """Tidy the table of the episode ``env`` was just reset to (``obs`` is not read)."""
        core = env.unwrapped
        cfg = self.config
        table = core.config.table
        report = EpisodeReport()
        t0 = time.perf_counter()
        imaginer = self._build_imaginer(core)
        w, h = imaginer.size
        cam_id = core.scene.camera_ids[cfg.camera]
        cam = Camera.of(core.model, core.data, cam_id, w, h)
        if self._shapes is None:
            self._shapes = model_shapes(core.scene)  # the object models the robot knows
        dw, dh = cfg.depth_size
        reader = TableReader(
            imaginer.segment_rgb,
            cam,
            table,
            imaginer.object_area,
            self._shapes,
            Camera.of(core.model, core.data, cam_id, dw, dh) if cfg.depth else None,
        )
        est = reader.image  # reads the imagined goal mask, seen by the same camera

        def look() -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32] | None]:
            rgb = np.asarray(core.render_images(cfg.camera, w, h, ("rgb",))["rgb"])
            depth = core.render_images(cfg.camera, dw, dh, ("depth",))["depth"] if cfg.depth else None
            return rgb, depth

        rgb, depth = look()
        t_build = time.perf_counter() - t0
        # 1. the objects on the table
        t1 = time.perf_counter()
        seg, found = reader.read(rgb, depth)
        if cfg.initial_poses == "simulator":
            names = list(core.object_names)
            initial = np.array([(p[0], p[1], quat_yaw(p[3:])) for p in core.object_poses()]).reshape(-1, 3)
        else:
            found = found[: core.config.max_objects]
            names = [e.name for e in found]
            initial = np.array([e.pose for e in found]).reshape(-1, 3)
        t_perceive = time.perf_counter() - t1
        # 2. the imagined goal, 3. a target per object
        t2 = time.perf_counter()
        goal = imaginer.imagine(rgb)
        t_imagine = time.perf_counter() - t2
        counts = dict(Counter(names))
        style = TidyStyle(arrangement=cfg.style)
        if self._targets is None:
            self._targets = ESTIMATORS.get(cfg.estimator).make(cfg.weights)
        targets = self._targets.read(GoalView(goal, imaginer, cam, est, table, counts, style))
        goals = assign_targets(names, initial[:, :2], targets)
        no_target = np.isnan(goals).any(axis=1)
        goals[no_target] = initial[no_target]  # nothing to aim for: it stays
        self.last = Imagination(rgb, seg, goal.tidy_mask, goal.tidy_rgb, names, initial, targets, goals)
        report.extra = {
            "perceived_objects": names,
            "initial_poses": np.round(initial, 4).tolist(),
            "goal_found": targets.found,
            "goal_count_consistent": targets.count_consistent,
            "goal_fixes": targets.fixes,
            "targets": np.round(goals, 4).tolist(),
            "objects_without_target": int(no_target.sum()),
            "setup_s": round(t_build, 3),
            "perception_s": round(t_perceive, 3),
            "imagination_s": round(t_imagine, 3),
        }
        if not names:
            report.gave_up = "saw no objects on the table"
            return report
        # 4. tidy, looking again before each decision
        belief = np.array([[x, y, table.height, *yaw_quat(yaw)] for x, y, yaw in initial])
        lost = np.zeros(len(names), bool)
        executor = ArmExecutor(env, on_step)
        if self._ik is None:
            self._ik = ArmIK()
        skill: PickPlace | None = None

        def perceive() -> npt.NDArray[np.float64]:
            held = None if skill is None else skill.holding
            if held is None:
                seen = reader.read(*look(), counts)[1]
                _update(belief, lost, names, seen, table.height, cfg.track_gate, cfg.min_iou)
                return belief.copy()
            # The object in the hand: where the grasp put it, turned as the camera sees it from
            # above (the top-down map keeps its footprint while it is lifted). Without depth the
            # skill tracks it from the grasp alone (track_held), so there is nothing to look at.
            out = belief.copy()
            if cfg.depth:
                assert skill is not None
                tracked = skill.held_pose()
                assert tracked is not None
                out[held] = tracked
                seen = reader.read(*look(), counts, resting=False)[1]
                _see_held(out, held, names[held], seen, HELD_GATE, cfg.min_iou)
            return out

        def after_move(result: MoveReport) -> None:
            if result.placed:
                x, y, yaw = result.target
                belief[result.slot] = (x, y, table.height, *yaw_quat(yaw))
            elif result.executed:
                lost[result.slot] = True  # it may have fallen anywhere: the next look finds it

        skill = PickPlace(
            executor,
            perceive,
            cfg.loop.skill,
            self.seed,
            self._ik,
            names=names,
            scene=core.scene.believed(names),
            track_held=not cfg.depth,
        )
        home = core.scene.home_qpos[core.scene.qpos_planning]
        goal_list = [(float(g[0]), float(g[1]), float(g[2])) for g in goals]
        run_moves(skill, names, perceive, goal_list, table, cfg.loop, home, report, after_move)
        return report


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
