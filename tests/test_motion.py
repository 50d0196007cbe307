"""Collision checking and RRT-Connect planning of the Fetch arm in a FetchTidy scene."""

from __future__ import annotations

import numpy as np
import pytest

from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.errors import ConfigError
from fetch_tidy.motion.collision import CollisionChecker
from fetch_tidy.motion.grasps import hand_quat, top_down_grasps
from fetch_tidy.motion.ik import READY_SEED, ArmIK
from fetch_tidy.motion.planner import MotionPlanner, PlannerConfig


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    env = FetchTidyEnv(object_set="proxy", cache_dir=tmp_path_factory.mktemp("cache"))
    env.reset(seed=3, options={"objects": ["003_cracker_box", "006_mustard_bottle", "005_tomato_soup_can"]})
    yield env
    env.close()


def _limits(env):
    m = env.model
    j = m.actuator_trnid[env.scene.act_planning, 0]
    return m.jnt_range[j, 0], m.jnt_range[j, 1]


def test_checker_sees_table_objects_and_the_tuck_is_free(scene):
    checker = CollisionChecker(scene.scene, clearance=0.01)
    checker.sync(scene.data.qpos)
    assert checker.is_free(scene.data.qpos[scene.scene.qpos_planning])  # the tucked start pose
    ik = ArmIK()
    box = scene.object_poses()[0]
    # The gripper inside the cracker box: a collision with that object.
    r = ik.solve(box[:3] + [0, 0, 0.08], hand_quat(0.0), READY_SEED)
    assert r.converged
    hits = checker.collisions(r.q)
    assert any("object0" in (a, b) for a, b, _ in hits)
    checker.ignore((0,))
    assert not any("object0" in (a, b) for a, b, _ in checker.collisions(r.q))
    # Fingertips 5 mm into the table top.
    low = ik.solve([0.55, 0.3, scene.config.table.height + 0.0185 - 0.005], hand_quat(0.0), READY_SEED)
    assert low.converged and any("table" in (a, b) for a, b, _ in checker.collisions(low.q))


def test_planned_paths_are_collision_free_at_fine_resolution(scene):
    checker = CollisionChecker(scene.scene, clearance=0.01)
    checker.sync(scene.data.qpos)
    lo, hi = _limits(scene)
    planner = MotionPlanner(checker, lo, hi, PlannerConfig(), seed=1)
    ik = ArmIK()
    start = scene.data.qpos[scene.scene.qpos_planning].copy()
    names = scene.object_names
    fine = CollisionChecker(scene.scene, clearance=0.0)
    fine.sync(scene.data.qpos)
    for slot, pose in enumerate(scene.object_poses()):
        g = top_down_grasps(names[slot], 0.0)[0]
        # Above the object, beyond the other objects: the path has to leave the tuck and swing over the table.
        r = ik.solve_seeds(pose[:3] + [0, 0, 0.3], hand_quat(g.hand_yaw), [READY_SEED])
        assert r.converged
        result = planner.plan(start, r.q)
        assert result.success, result.reason
        np.testing.assert_allclose(result.path[0], start, atol=1e-9)
        np.testing.assert_allclose(result.path[-1], r.q, atol=1e-6)
        for a, b in zip(result.path[:-1], result.path[1:], strict=True):
            assert fine.segment_free(a, b, step=0.002)
        start = r.q


def test_failures_say_why(scene):
    checker = CollisionChecker(scene.scene)
    checker.sync(scene.data.qpos)
    lo, hi = _limits(scene)
    planner = MotionPlanner(checker, lo, hi, PlannerConfig(max_checks=2000, attempts=1))
    start = scene.data.qpos[scene.scene.qpos_planning].copy()
    outside = start.copy()
    outside[1] = hi[1] + 0.5
    assert "joint limits" in planner.plan(start, outside).reason
    ik = ArmIK()
    box = scene.object_poses()[0]
    inside = ik.solve(box[:3] + [0, 0, 0.08], hand_quat(0.0), READY_SEED).q
    res = planner.plan(start, inside)
    assert not res.success and "goal in collision" in res.reason and "object0" in res.reason


def test_planner_is_chosen_by_name():
    assert PlannerConfig(planner="PRM").planner == "PRM"
    with pytest.raises(ConfigError, match="RRTConnect"):
        PlannerConfig(planner="Dijkstra")


class _Wall:
    """A 2-D world with a wall across the straight line from (-0.5, 0) to (0.5, 0), open above
    ``top``; each check takes ``delay`` seconds (e.g. a millisecond: a very busy machine)."""

    def __init__(self, top: float = 0.6, delay: float = 0.0) -> None:
        self.top, self.delay, self.checks = top, delay, 0

    def is_free(self, q, clearance=None):
        import time

        self.checks += 1
        if self.delay:
            time.sleep(self.delay)
        return not (abs(q[0]) < 0.1 and q[1] < self.top)

    def collisions(self, q):
        return [] if self.is_free(q) else [("arm", "wall", 0.0)]

    def segment_free(self, a, b, resolution):
        return all(self.is_free(a + t * (b - a)) for t in np.linspace(0, 1, 50))


def test_a_wall_clock_net_that_ends_planning_is_recorded():
    from fetch_tidy.motion.planner import MotionPlanner, PlannerConfig

    cfg = PlannerConfig(max_checks=100000, timeout=0.05, attempts=2)
    result = MotionPlanner(_Wall(top=0.999, delay=0.001), -np.ones(2), np.ones(2), cfg, 0).plan([-0.5, 0.0], [0.5, 0.0])
    assert not result.success
    assert result.wall_clock_nets == 2 and "ended 2 of them first" in result.reason


def test_plans_depend_on_the_planner_seed_and_its_own_queries_only():
    """An episode run after another in one process plans as it would first: OMPL's process-wide
    generator is reseeded for every attempt."""
    cfg = PlannerConfig(simplify=False)

    def paths(seed):
        planner = MotionPlanner(_Wall(), -np.ones(2), np.ones(2), cfg, seed)
        return [planner.plan([-0.5, 0.0], [0.5, 0.0]).path for _ in range(2)]

    first = paths(5)
    MotionPlanner(_Wall(), -np.ones(2), np.ones(2), cfg, 9).plan([-0.5, 0.1], [0.5, 0.0])  # other work between
    again = paths(5)
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(first[0], first[1])  # each query samples anew
    assert not np.array_equal(first[0], paths(6)[0])  # the seed matters


@pytest.mark.parametrize("object_set", ["proxy", "ycb"])
def test_a_held_object_collides_with_the_other_objects(object_set, tmp_path):
    """Carried into a neighbour, the held object is a collision, whichever slots the two are in.

    MuJoCo 4.1 filters body pairs by per-body contact bits: the checker keeps them the union of
    its geoms' bits, else a held object in a higher slot passes through the lower ones."""
    env = FetchTidyEnv(object_set=object_set, cache_dir=tmp_path)
    env.reset(seed=3, options={"objects": ["003_cracker_box", "004_sugar_box", "005_tomato_soup_can"]})
    sc = env.scene
    checker = CollisionChecker(sc, clearance=0.01)
    q = env.data.qpos[sc.qpos_planning].copy()
    for held, other in [(0, 1), (1, 0), (2, 0), (1, 2)]:
        qpos = env.data.qpos.copy()
        a, b = sc.slot_qpos[held], sc.slot_qpos[other]
        qpos[a : a + 3] = qpos[b : b + 3] + [0.03, 0.02, 0.05]  # its bottom in the other's top
        checker.sync(qpos)
        assert checker.is_free(q)  # resting objects do not collide with each other in the checks
        checker.hold(held)
        assert not checker.is_free(q), (held, other)
        assert other in checker.blocking_slots(q)
        m = checker.model
        for body in (sc.slot_bodies[held], sc.slot_bodies[other]):
            geoms = m.geom_bodyid == body
            assert m.body_contype[body] == np.bitwise_or.reduce(m.geom_contype[geoms])
            assert m.body_conaffinity[body] == np.bitwise_or.reduce(m.geom_conaffinity[geoms])
        checker.hold(None)
        assert checker.is_free(q)
    env.close()


def test_planning_escalates_its_budget_before_giving_up():
    """Around the wall, 20 checks are too few; each further attempt gets ten times more."""
    flat = MotionPlanner(_Wall(), -np.ones(2), np.ones(2), PlannerConfig(max_checks=20, attempts=3, escalation=1), 3)
    result = flat.plan([-0.5, 0.0], [0.5, 0.0])
    assert not result.success and "(20, 20, 20 checks)" in result.reason
    cfg = PlannerConfig(max_checks=20, attempts=4, escalation=10, simplify=False)
    assert [cfg.budget(a)[0] for a in (1, 2, 3, 4)] == [20, 200, 2000, 20000]
    result = MotionPlanner(_Wall(), -np.ones(2), np.ones(2), cfg, 3).plan([-0.5, 0.0], [0.5, 0.0])
    assert result.success and result.attempts > 1
    with pytest.raises(ConfigError, match="escalation"):
        PlannerConfig(escalation=0.5)
