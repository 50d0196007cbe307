"""Time parameterisation: the trajectory passes the waypoints and keeps every joint within its limits."""

from __future__ import annotations

import numpy as np
import pytest

from fetch_tidy.errors import ConfigError
from fetch_tidy.motion.trajectory import time_parameterize

V = np.array([0.1, 1.2, 1.4, 1.5, 1.5, 1.5, 2.2, 2.2])
A = np.array([0.5, 1.5, 1.5, 1.5, 1.5, 1.5, 2.5, 2.5])


def _rates(traj, dt=1e-3):
    t = np.arange(0.0, traj.duration + dt, dt)
    q = np.array([traj.sample(x) for x in t])
    v = np.diff(q, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    return q, v, a


@pytest.mark.parametrize("stop", [True, False])
def test_limits_hold_and_the_path_is_followed(stop):
    rng = np.random.default_rng(3)
    w = np.cumsum(rng.uniform(-0.4, 0.4, (6, 8)), axis=0)
    if not stop:  # a dense straight line, as the approach moves use
        w = np.linspace(w[0], w[1], 12)
    traj = time_parameterize(w, V, A, stop_at_waypoints=stop)
    q, v, a = _rates(traj)
    np.testing.assert_allclose(q[0], w[0], atol=1e-9)
    np.testing.assert_allclose(traj.sample(traj.duration + 1.0), w[-1], atol=1e-12)
    assert np.all(np.abs(v) <= V * 1.01 + 1e-6)
    # Accelerations of a trapezoid are bounded; the finite-difference spike at a ramp switch is one sample.
    assert np.percentile(np.abs(a).max(axis=1), 99) <= A.max() * 1.05
    if stop:  # the arm is at each waypoint at the end of its segment
        ends = np.cumsum([p.duration for p in traj.pieces])
        for k, t in enumerate(ends[:-1]):
            np.testing.assert_allclose(traj.sample(t), w[k + 1], atol=1e-6)


def test_a_slower_joint_sets_the_pace_and_all_joints_arrive_together():
    w = np.zeros((2, 8))
    w[1, 0] = 0.1  # torso 10 cm at 0.1 m/s
    w[1, 1] = 0.1
    traj = time_parameterize(w, V, A)
    assert traj.duration > 1.0  # at least distance / speed for the torso
    mid = traj.sample(traj.duration / 2)
    assert mid[0] == pytest.approx(0.05, abs=1e-6) and mid[1] == pytest.approx(0.05, abs=1e-6)


def test_speed_scale_slows_down_and_bad_limits_are_rejected():
    w = np.array([np.zeros(8), np.full(8, 0.5)])
    assert time_parameterize(w, V, A, 0.5).duration > time_parameterize(w, V, A).duration * 1.4
    with pytest.raises(ConfigError, match="speed_scale"):
        time_parameterize(w, V, A, 0.0)
    with pytest.raises(ConfigError, match="positive"):
        time_parameterize(w, V[:3], A)


def test_a_minimum_duration_slows_the_same_path_uniformly():
    w = np.linspace(np.zeros(8), np.full(8, 0.05), 10)
    fast = time_parameterize(w, V, A, stop_at_waypoints=False)
    slow = time_parameterize(w, V, A, stop_at_waypoints=False, min_duration=3 * fast.duration)
    assert slow.duration == pytest.approx(3 * fast.duration)
    for f in (0.0, 0.2, 0.5, 0.9, 1.0):  # the same place at the same fraction of the time
        np.testing.assert_allclose(slow.sample(f * slow.duration), fast.sample(f * fast.duration), atol=1e-12)
    _, v_fast, _ = _rates(fast)
    _, v_slow, _ = _rates(slow)
    assert np.abs(v_slow).max() == pytest.approx(np.abs(v_fast).max() / 3, rel=0.02)
    floor_below = time_parameterize(w, V, A, stop_at_waypoints=False, min_duration=0.5 * fast.duration)
    assert floor_below.duration == fast.duration  # never sped up
