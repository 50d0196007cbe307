"""The skills act through the Robot interface alone: a robot with no simulator behind it drives a pick and place."""

from __future__ import annotations

import numpy as np

from fetch_tidy import constants as C
from fetch_tidy.agents.skills.executor import ArmExecutor
from fetch_tidy.agents.skills.pick_place import PickPlace
from fetch_tidy.agents.skills.pick_place_config import PickPlaceConfig
from fetch_tidy.agents.skills.robot import ArmFacts, SimRobot
from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.envs.config import FetchTidyConfig
from fetch_tidy.geometry import compose_pose, relative_pose
from fetch_tidy.motion.ik import ArmIK
from fetch_tidy.scene.builder import build_scene
from fetch_tidy.scene.catalog import object_info
from fetch_tidy.scene.object_sets import load_library

CAN = "005_tomato_soup_can"


class KinematicRobot:
    """A robot with no simulator: its joints go where they are told, its fingers stop on the one
    object when they close around it, and the object moves with the hand while held.

    It has what the :class:`~fetch_tidy.agents.skills.robot.Robot` protocol lists and nothing else:
    no env, no live model, no camera (a look would fail the test)."""

    def __init__(self, config: FetchTidyConfig, cache_dir, start: np.ndarray) -> None:
        library = load_library("proxy", (CAN,), None, cache_dir)
        self.workspace = build_scene(library, config.table, 1)  # its own model, as a robot loads its MJCF
        self.arm = ArmFacts.of(self.workspace)
        self.config, self.control_dt = config, config.control_dt
        self.steps, self.step_time = 0, 0.0
        self._q = self.arm.home.copy()
        self._cmd = self._q.copy()
        self._gap = C.FINGER_OPEN
        self._ik = ArmIK()
        self.pose = start.copy()  # the object's (7,) pose
        self._held: tuple[np.ndarray, np.ndarray] | None = None
        self.width = 2 * object_info(CAN).half_extents[0]

    def joints(self):
        return self._q.copy()

    def fingers(self):
        return np.full(2, self._gap)

    def commanded(self):
        return self._cmd.copy()

    def step(self, q_target, gripper: float) -> None:
        self._cmd = np.clip(np.asarray(q_target, dtype=np.float64), self.arm.lower, self.arm.upper)
        self._q = self._cmd.copy()
        pos, quat = self._ik.grip_pose(self._q)
        opening = (gripper + 1.0) / 2.0 * C.FINGER_OPEN
        around = np.linalg.norm(pos[:2] - self.pose[:2]) < 0.02 and pos[2] < self.pose[2] + object_info(CAN).height
        if opening < self.width / 2 and (around or self._held is not None):
            self._gap = self.width / 2
            if self._held is None:
                self._held = relative_pose(pos, quat, self.pose[:3], self.pose[3:])
        else:
            self._gap = opening
            if self._held is not None:  # let go: it stands where it was set down
                self._held = None
                self.pose[2] = self.config.table.height
        if self._held is not None:
            p, q = compose_pose(pos, quat, *self._held)
            self.pose = np.concatenate([p, q])
        self.steps += 1

    def images(self, camera, width, height, kinds):
        raise AssertionError("the pick looked through a camera")

    def camera(self, camera, width, height):
        raise AssertionError("the pick asked for a camera")

    def attach(self, slot):
        assert slot is None, "physical grasping never welds"  # releasing (None) is always allowed

    def perceive(self):
        return self.pose[None].copy()


def test_a_robot_without_a_simulator_picks_and_places(cache_dir):
    config = FetchTidyConfig(object_set="proxy", cache_dir=cache_dir, min_objects=1, max_objects=1)
    start = np.array([0.55, 0.2, config.table.height, 1.0, 0.0, 0.0, 0.0])
    robot = KinematicRobot(config, cache_dir, start)
    skill = PickPlace(ArmExecutor(robot), robot.perceive, [CAN], PickPlaceConfig())
    target = (0.62, -0.25, 0.0)
    report = skill.move(0, target)
    assert report.placed, report.reason
    assert robot.steps > 50 and robot._held is None
    assert np.hypot(robot.pose[0] - target[0], robot.pose[1] - target[1]) < 0.03


def test_the_sim_robot_hands_out_its_own_model_and_plain_arm_facts(cache_dir):
    env = FetchTidyEnv(object_set="proxy", cache_dir=cache_dir, min_objects=1, max_objects=2)
    try:
        env.reset(seed=0)
        robot = SimRobot(env)
        assert not hasattr(robot, "scene")
        assert robot.workspace.model is not env.model  # a copy: writing to it cannot move the simulation
        assert all(c is None for c in robot.workspace.slot_class)  # and it holds no object the env drew
        m, sc = env.model, env.scene
        np.testing.assert_array_equal(robot.arm.kp, m.actuator_gainprm[sc.act_planning, 0])
        assert robot.arm.lower.shape == robot.arm.upper.shape == (8,)
        assert (robot.arm.lower < robot.arm.upper).all() and (robot.arm.lag() > 0).all()
        np.testing.assert_array_equal(robot.arm.home, sc.home_qpos[sc.qpos_planning])
    finally:
        env.close()
