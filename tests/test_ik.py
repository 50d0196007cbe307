"""mink IK of the gripper: solutions reach their targets within joint limits; failures say so."""

from __future__ import annotations

import numpy as np
import pytest

from fetch_tidy.geometry import quat_tilt
from fetch_tidy.motion.ik import TOP_DOWN_QUAT, ArmIK

SEED = np.array([0.2, 0.0, 0.6, 0.0, 1.5, 0.0, 1.0, 0.0])


@pytest.fixture(scope="module")
def ik():
    return ArmIK()


@pytest.mark.parametrize("target", [(0.55, 0.0, 0.50), (0.7, 0.25, 0.55), (0.45, -0.3, 0.6), (0.6, 0.1, 0.9)])
def test_solution_reaches_target_within_limits(ik, target):
    res = ik.solve(target, seed=SEED)
    assert res.converged
    pos, quat = ik.grip_pose(res.q)
    np.testing.assert_allclose(pos, target, atol=2.5e-3)
    # Top-down: the gripper's x axis points at the floor, i.e. the site frame is TOP_DOWN_QUAT up to sign.
    assert abs(abs(np.dot(quat, TOP_DOWN_QUAT)) - 1.0) < 1e-3
    lo, hi = ik.model.jnt_range[:, 0], ik.model.jnt_range[:, 1]
    jnt = [ik.model.jnt_qposadr.tolist().index(int(a)) for a in ik.qpos_idx]
    assert np.all(res.q >= lo[jnt] - 1e-6) and np.all(res.q <= hi[jnt] + 1e-6)


def test_unreachable_target_is_reported(ik):
    res = ik.solve((1.6, 0.0, 0.5), seed=SEED)
    assert not res.converged
    assert res.position_error > 0.1


def test_differential_step_moves_toward_the_target(ik):
    start = ik.solve((0.6, 0.0, 0.6), seed=SEED)
    pos0, _ = ik.grip_pose(start.q)
    target = pos0 + np.array([0.02, -0.01, 0.01])
    vel = ik.velocity(start.q, target, TOP_DOWN_QUAT, dt=0.04)
    pos1, quat1 = ik.grip_pose(start.q + vel * 0.04)
    assert np.linalg.norm(target - pos1) < 0.3 * np.linalg.norm(target - pos0)
    assert abs(abs(np.dot(quat1, TOP_DOWN_QUAT)) - 1.0) < 1e-3
    assert quat_tilt(TOP_DOWN_QUAT) == pytest.approx(np.pi / 2)


def test_random_targets_are_reached_within_2_mm_and_1_degree_or_reported(ik):
    rng = np.random.default_rng(7)
    converged = 0
    for _ in range(40):
        target = rng.uniform([0.2, -0.7, 0.3], [1.1, 0.7, 1.1])  # some out of reach
        yaw = rng.uniform(-np.pi, np.pi)
        quat = np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)])
        full = np.zeros(4)
        import mujoco

        mujoco.mju_mulQuat(full, quat, TOP_DOWN_QUAT)
        res = ik.solve_seeds(target, full, [SEED, np.zeros(8)])
        pos, q = ik.grip_pose(res.q)
        pos_err = np.linalg.norm(pos - target)
        ang_err = 2 * np.degrees(np.arccos(min(1.0, abs(float(np.dot(q, full))))))
        if res.converged:
            converged += 1
            assert pos_err <= 2e-3 and ang_err <= 1.0
        else:
            assert pos_err > 2e-3 or ang_err > 1.0 - 1e-9 or res.orientation_error >= 1e-2
    assert 10 <= converged < 40  # both outcomes were exercised
