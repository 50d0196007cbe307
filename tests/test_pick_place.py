"""Pick-and-place in FetchTidy-v0: friction grasps carry objects with no weld; the oracle tidies a small table."""

from __future__ import annotations

import numpy as np
import pytest

from fetch_tidy.agents.oracle import OracleConfig, OracleGoalAgent
from fetch_tidy.agents.skills.executor import ArmExecutor
from fetch_tidy.agents.skills.move_record import Sighting
from fetch_tidy.agents.skills.pick_place import PickPlace
from fetch_tidy.agents.skills.pick_place_config import PickPlaceConfig
from fetch_tidy.agents.skills.robot import SimRobot
from fetch_tidy.envs import FetchTidyEnv
from fetch_tidy.envs.config import DEFAULT_OBJECTS
from fetch_tidy.errors import ConfigError
from fetch_tidy.geometry import quat_tilt, quat_yaw
from fetch_tidy.judges.arrangement import judge_arrangement


@pytest.fixture
def env(cache_dir):
    e = FetchTidyEnv(object_set="proxy", cache_dir=cache_dir, min_objects=1, max_objects=3)
    yield e
    e.close()


def _carry(env, grasp, objects=("005_tomato_soup_can", "009_gelatin_box")):
    env.reset(seed=4, options={"objects": list(objects)})
    table = env.config.table.height
    held = []

    def on_step(obs, info):
        obj = env.object_poses()[0]
        grip = env.data.site_xpos[env.scene.grip_site]
        if obj[2] > table + 0.03:  # off the table: only the hand can hold it up
            held.append((obj[:3] - grip, env.data.eq_active.copy()))

    robot = SimRobot(env, on_step)
    skill = PickPlace(ArmExecutor(robot), env.object_poses, env.object_names, PickPlaceConfig(grasp=grasp))
    target = (0.62, -0.25, 0.0)
    report = skill.move(0, target)
    return report, held, target


def test_a_friction_grasp_carries_the_object_with_no_equality_active(env):
    report, held, target = _carry(env, "physical")
    assert report.placed, report.reason
    assert len(held) > 50  # lifted for two seconds at least
    offsets = np.array([h[0] for h in held])
    assert np.ptp(offsets, axis=0).max() < 0.02  # it moves with the hand
    assert not any(h[1].any() for h in held)  # and no weld holds it
    final = env.object_poses()[0]
    assert np.hypot(final[0] - target[0], final[1] - target[1]) < 0.03


@pytest.mark.parametrize("name", DEFAULT_OBJECTS)
def test_the_friction_grasp_carries_every_default_object(name, ycb_dir, cache_dir):
    """Each object of the default draw, alone on the table, is lifted, carried 45 cm across it
    and set down on its target by the fingers' friction alone."""
    env = FetchTidyEnv(object_set="ycb", ycb_dir=ycb_dir, cache_dir=cache_dir, min_objects=1, max_objects=1)
    try:
        report, held, target = _carry(env, "physical", [name])
        assert report.placed, report.reason
        assert len(held) > 50, "lifted for two seconds at least"
        offsets = np.array([h[0] for h in held])
        # It moves with the hand: a tall box may swing a little about the fingers' line (the
        # sugar box's centre, 14 cm below them, by about 3 cm), nothing slides out.
        assert np.ptp(offsets, axis=0).max() < 0.04
        assert not any(h[1].any() for h in held)  # and no weld holds it
        final = env.object_poses()[0]
        assert np.hypot(final[0] - target[0], final[1] - target[1]) < 0.03
        assert quat_tilt(final[3:]) < 0.2  # set down upright
    finally:
        env.close()


def test_attach_mode_welds_only_while_held(env):
    report, held, _ = _carry(env, "attach")
    assert report.placed, report.reason
    assert held and all(h[1][env.scene.slot_welds[0]] for h in held)
    assert not env.data.eq_active.any()


def test_bad_grasp_mode_is_rejected():
    with pytest.raises(ConfigError, match="physical, attach"):
        PickPlaceConfig(grasp="glue")


def test_the_oracle_tidies_three_objects(env):
    env.reset(seed=11, options={"objects": ["003_cracker_box", "005_tomato_soup_can", "008_pudding_box"]})
    report = OracleGoalAgent(OracleConfig()).run_episode(env, {})
    verdict = judge_arrangement(env.object_names, env.object_poses(), env.goal_poses, env.config.table)
    assert verdict.success, (report, verdict)
    assert report.moves and all(m.placed for m in report.moves)


def _stale_first_look(env, looks):
    """The env's object poses, but the first look puts the can (slot 0) 5 cm off where it stands;
    each look's can position is appended to ``looks``."""

    def perceive():
        poses = env.object_poses()
        if not looks:  # a stale first look
            poses[0, :2] += [0.0, 0.05]
        looks.append(poses[0, :2].copy())
        return poses

    return perceive


def test_a_missed_grasp_is_tried_again_from_a_fresh_look(env):
    """The first look puts the can 5 cm off where it stands: the fingers close on nothing, the
    skill looks again and picks it from where it really is; the record shows both tries."""
    env.reset(seed=4, options={"objects": ["005_tomato_soup_can", "009_gelatin_box"]})
    looks: list[np.ndarray] = []
    perceive = _stale_first_look(env, looks)
    skill = PickPlace(ArmExecutor(SimRobot(env)), perceive, env.object_names, PickPlaceConfig())
    report = skill.move(0, (0.62, -0.25, 0.0))
    assert report.placed, report.reason
    assert report.attempts == 2
    assert [t.outcome for t in report.tries] == ["retry", "placed"]
    assert report.tries[0].reason.startswith("grasp missed") and report.tries[0].closed_at > 0
    assert abs(report.start[1] - looks[0][1]) < 1e-9  # the record keeps what the move first believed


def _move_seen_past_the_hand(env, look_from):
    """Move the can with a perceiver the hand hides it from: while the grip site is within 12 cm of
    it (seen from above) the last belief stays. The first look puts it 5 cm off. Returns the tries'
    outcomes and the joints at each later look."""
    env.reset(seed=4, options={"objects": ["005_tomato_soup_can", "009_gelatin_box"]})
    executor = ArmExecutor(SimRobot(env))
    belief: list[np.ndarray] = []
    at_look = []

    def perceive():
        poses = env.object_poses()
        grip = env.data.site_xpos[env.scene.grip_site]
        if not belief:
            poses[0, :2] += [0.0, 0.05]  # a stale first look
        else:
            at_look.append(executor.q.copy())
            if np.hypot(*(grip[:2] - poses[0, :2])) < 0.12:
                poses[0] = belief[-1][0]  # the hand hides the can: the belief stays
        belief.append(poses.copy())
        return poses

    skill = PickPlace(executor, perceive, env.object_names, PickPlaceConfig(), look_from=look_from)
    report = skill.move(0, (0.62, -0.25, 0.0))
    return [t.outcome for t in report.tries], at_look


def test_after_a_miss_the_hand_leaves_the_view_before_the_next_look(env):
    """The fingers close on nothing where the stale look put the can and the hand hovers near it;
    with ``look_from`` the empty hand goes there before looking again, sees the can where it is and
    places it. Without it, every try goes back to the stale spot."""
    home = env.scene.home_qpos[env.scene.qpos_planning]
    tries, at_look = _move_seen_past_the_hand(env, home)
    assert tries == ["retry", "placed"]
    assert any(np.abs(q - home).max() < 0.02 for q in at_look)
    assert _move_seen_past_the_hand(env, None)[0] == ["retry"] * 3


def test_an_object_not_seen_after_a_miss_is_not_grasped_blindly_until_a_look_finds_it(env):
    """The stale first look makes the fingers miss; the look for the can then does not see it (as
    if knocked out of view): the move ends after that one try, and the next move is refused without
    moving the robot. Once a look finds it again, it is picked and placed."""
    env.reset(seed=4, options={"objects": ["005_tomato_soup_can", "009_gelatin_box"]})
    perceive = _stale_first_look(env, [])
    seen = {"now": False}

    def look_for(slot):
        assert slot == 0
        return Sighting.SEEN if seen["now"] else Sighting.NOT_SEEN

    home = env.scene.home_qpos[env.scene.qpos_planning]
    skill = PickPlace(
        ArmExecutor(SimRobot(env)), perceive, env.object_names, PickPlaceConfig(), look_from=home, look_for=look_for
    )
    first = skill.move(0, (0.62, -0.25, 0.0))
    assert [t.outcome for t in first.tries] == ["retry"] and first.reason.endswith(Sighting.NOT_SEEN.value)
    steps = skill.executor.steps
    refused = skill.move(0, (0.62, -0.25, 0.0))
    assert not refused.executed and refused.reason == Sighting.NOT_SEEN.value and skill.executor.steps == steps
    seen["now"] = True
    assert skill.move(0, (0.62, -0.25, 0.0)).placed


def test_where_the_arm_cannot_lift_straight_up_it_lifts_leaning_away(env):
    """A tall box close to the robot, held at its top and to be lifted 30 cm: the arm has no IK
    that far straight up, so the lift leans away from the base (and the record says so)."""
    import mujoco

    from fetch_tidy.geometry import yaw_quat

    env.reset(seed=4, options={"objects": ["003_cracker_box"]})
    a = env.scene.slot_qpos[0]
    env.data.qpos[a : a + 3] = [0.385, -0.114, env.config.table.height]
    env.data.qpos[a + 3 : a + 7] = yaw_quat(np.radians(85.0))
    env.data.qvel[:] = 0.0
    mujoco.mj_forward(env.model, env.data)
    skill = PickPlace(ArmExecutor(SimRobot(env)), env.object_poses, env.object_names, PickPlaceConfig(lift=0.3))
    report = skill.move(0, (0.588, 0.2185, 0.0))
    assert report.placed, report.reason
    assert report.tries[0].lift_deg < 90


def test_the_drill_is_carried_by_its_handle_to_its_goal(ycb_dir, cache_dir):
    """The power drill lying flat is held by its handle, off its centre, and lands on its goal
    turned as asked: the grasp spot, not the footprint centre, goes between the fingers."""
    import math

    import mujoco

    from fetch_tidy.geometry import quat_yaw, yaw_quat

    env = FetchTidyEnv(
        object_set="ycb",
        ycb_dir=ycb_dir,
        cache_dir=cache_dir,
        objects=("035_power_drill",),
        min_objects=1,
        max_objects=1,
    )
    try:
        env.reset(seed=4, options={"objects": ["035_power_drill"]})
        a = env.scene.slot_qpos[0]
        env.data.qpos[a : a + 3] = [0.62, 0.2, env.config.table.height + 0.002]
        env.data.qpos[a + 3 : a + 7] = yaw_quat(math.radians(40.0))
        env.data.qvel[:] = 0.0
        mujoco.mj_forward(env.model, env.data)
        for _ in range(50):
            mujoco.mj_step(env.model, env.data)
        target = (0.6, -0.2, math.radians(-20.0))
        skill = PickPlace(ArmExecutor(SimRobot(env)), env.object_poses, env.object_names, PickPlaceConfig())
        report = skill.move(0, target)
        assert report.placed, report.reason
        final = env.object_poses()[0]
        assert np.hypot(final[0] - target[0], final[1] - target[1]) < 0.03
        assert abs(math.remainder(quat_yaw(final[3:]) - target[2], math.pi)) < math.radians(10.0)
    finally:
        env.close()


def test_a_neighbour_that_blocks_every_grasp_is_moved_out_of_the_way_first(env):
    """A sugar box with a cracker box 5 mm from its narrow side: no finger fits between them, and
    the cracker box is already at its goal. The loop sets the box aside, moves the sugar box, and
    brings the cracker box back; the record shows the blocked move and the buffer move."""
    import mujoco

    from fetch_tidy.agents.base import EpisodeReport
    from fetch_tidy.agents.skills.tidy_loop import LoopConfig, run_moves

    env.reset(seed=4, options={"objects": ["004_sugar_box", "003_cracker_box"]})
    z = env.config.table.height
    stand = {0: (0.60, 0.0), 1: (0.60 + 0.0235 + 0.005 + 0.036, 0.0)}
    for slot, (x, y) in stand.items():
        a = env.scene.slot_qpos[slot]
        env.data.qpos[a : a + 7] = [x, y, z, 1.0, 0.0, 0.0, 0.0]
    env.data.qvel[:] = 0.0
    mujoco.mj_forward(env.model, env.data)
    goals = [(0.55, -0.25, 0.0), (*stand[1], 0.0)]
    skill = PickPlace(ArmExecutor(SimRobot(env)), env.object_poses, env.object_names, PickPlaceConfig())
    report = EpisodeReport()
    home = env.scene.home_qpos[env.scene.qpos_planning]
    run_moves(skill, env.object_names, env.object_poses, goals, env.config.table, LoopConfig(), home, report)
    first = report.moves[0]
    assert (first.slot, first.executed, first.blocked_by) == (0, False, (1,)), first
    assert first.refused["grasp pose in collision"] > 0
    assert report.moves[1].slot == 1 and report.moves[1].to_buffer and report.moves[1].placed
    verdict = judge_arrangement(env.object_names, env.object_poses(), goals, env.config.table)
    assert verdict.success, (report.moves, verdict)


def test_where_no_path_reaches_the_place_pose_the_carry_goes_to_another_arm_configuration(env):
    """The first carry plan is made to fail: the skill solves the place pose again from the ready
    pose (with the grasp's configuration as the seed, IK can end with a roll joint at its limit),
    plans once more toward that configuration and places the can; the record counts it."""
    from fetch_tidy.motion.planner import PlanResult

    env.reset(seed=4, options={"objects": ["005_tomato_soup_can", "009_gelatin_box"]})
    skill = PickPlace(ArmExecutor(SimRobot(env)), env.object_poses, env.object_names, PickPlaceConfig())
    plan = skill.planner.plan
    held_goals = []

    def record(q_start, q_goal):
        if skill.holding is not None:
            held_goals.append(np.asarray(q_goal, dtype=np.float64).copy())
            if len(held_goals) == 1:
                return PlanResult(False, reason="no path (made to fail)")
        return plan(q_start, q_goal)

    skill.planner.plan = record  # type: ignore[method-assign]
    report = skill.move(0, (0.62, -0.25, 0.0))
    assert report.placed, report.reason
    assert report.other_goals == 1 and len(held_goals) >= 2  # (then, maybe, a correction above the spot)
    assert np.abs(held_goals[1] - held_goals[0]).max() > 0.2  # another configuration, not the same query


def test_the_gelatin_box_is_grasped_across_its_narrow_side_first(env):
    """Both of its sides fit the gripper; across the long one the open fingers have 4.5 mm a side,
    so the grasp with room comes first. (Every grasp of a box needs the same turn of the hand
    from pick to place, so that tie once fell to rounding: on this table, across the long side.)"""
    env.reset(seed=6, options={"objects": ["009_gelatin_box"]})
    skill = PickPlace(ArmExecutor(SimRobot(env)), env.object_poses, env.object_names, PickPlaceConfig())
    report = skill.move(0, (0.62, -0.25, 0.0))
    assert report.placed, report.reason
    assert report.tries[0].width == pytest.approx(0.074)


def test_a_side_that_missed_is_tried_after_the_others(env):
    """Every look puts the gelatin box 2.5 cm off along its short side: a grasp across that side
    puts a finger on its top and misses; the next try closes across the other side, which the
    error leaves between the fingers, and the box is placed (repeating the first grasp misses again)."""
    env.reset(seed=4, options={"objects": ["009_gelatin_box"]})

    def perceive():
        poses = env.object_poses()
        yaw = quat_yaw(poses[0, 3:])
        poses[0, :2] += 0.025 * np.array([np.cos(yaw), np.sin(yaw)])  # along the box's x: its short side
        return poses

    skill = PickPlace(ArmExecutor(SimRobot(env)), perceive, env.object_names, PickPlaceConfig())
    report = skill.move(0, (0.62, -0.25, 0.0))
    assert [t.outcome for t in report.tries] == ["retry", "placed"], report.tries
    assert report.tries[0].width == pytest.approx(0.074) and report.tries[0].reason.startswith("grasp missed")
    assert report.tries[1].width == pytest.approx(0.091)
