"""Jerk-limited PTP moves (kr16kin.motion.ptp, ruckig) against the closed-form duration of a
jerk-limited rest-to-rest move, finite differences, and RNEA torques of the result."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from kr16kin.dynamics import RATED_PAYLOAD, joint_torques
from kr16kin.motion.ptp import point_to_point

pytest.importorskip("ruckig")

Q0 = np.radians([10, -80, 95, 30, 40, -60])


def test_single_axis_matches_the_closed_form(kr16):
    """A long move of one axis reaches v and a: T = L/v + v/a + a/j (seven-segment profile)."""
    v, a, j = 2.0, 8.0, 80.0
    goal = Q0.copy()
    goal[0] += 2.5
    m = point_to_point(kr16, Q0, goal, velocity_limits=v, acceleration_limits=a, jerk_limits=j, torque_limits=False)
    assert m.duration == pytest.approx(2.5 / v + v / a + a / j, rel=1e-9)
    q, qd, qdd = m.evaluate([0.0, m.duration])
    np.testing.assert_allclose(q, [Q0, goal], atol=1e-12)
    np.testing.assert_allclose(qd, 0, atol=1e-12)
    np.testing.assert_allclose(qdd, 0, atol=1e-9)


def test_synchronised_straight_move_within_all_limits(kr16):
    goal = Q0 + np.array([0.9, 0.4, -0.6, 2.0, -0.8, 3.0])
    m = point_to_point(kr16, Q0, goal, payload=RATED_PAYLOAD)
    s = m.sample(4001)
    frac = (s.q - Q0) / (goal - Q0)  # phase synchronisation: every axis at the same fraction of its move
    np.testing.assert_allclose(frac, frac[:, :1].repeat(6, axis=1), atol=1e-9)
    lim = m.limits
    assert (np.abs(s.qd).max(axis=0) / lim.velocity).max() <= 1 + 1e-6
    assert (np.abs(s.qdd).max(axis=0) / lim.acceleration).max() <= 1 + 1e-6
    jerk = np.diff(s.qdd, axis=0) / np.diff(s.t)[:, None]
    assert (np.abs(jerk).max(axis=0) / m.jerk).max() <= 1.01
    tau = joint_torques(kr16, s.q, s.qd, s.qdd, RATED_PAYLOAD)
    assert (np.abs(tau).max(axis=0) / kr16.effort_limits).max() <= 1.01
    h = 1e-6
    t = np.linspace(0.05, m.duration - 0.05, 20)
    np.testing.assert_allclose((m.evaluate(t + h)[0] - m.evaluate(t - h)[0]) / (2 * h), m.evaluate(t)[1], atol=1e-6)


def test_torque_limits_slow_the_move_down(kr16):
    """ruckig knows no dynamics: with a tight torque limit on A2 the move is stretched until it holds."""
    goal = Q0 + np.array([0.0, 0.6, -0.4, 0.0, 0.0, 0.0])
    free = point_to_point(kr16, Q0, goal, payload=RATED_PAYLOAD, acceleration_limits=50.0, torque_limits=False)
    s = free.sample(2001)
    tau = np.abs(joint_torques(kr16, s.q, s.qd, s.qdd, RATED_PAYLOAD)).max(axis=0)
    lim = kr16.effort_limits.copy()
    lim[1] = 0.8 * tau[1]  # below what the free move needs, above gravity (the move starts at rest)
    m = point_to_point(kr16, Q0, goal, payload=RATED_PAYLOAD, acceleration_limits=50.0, torque_limits=lim)
    assert m.stretch > 1.0 and m.duration > free.duration
    s = m.sample(4001)
    ratio = np.abs(joint_torques(kr16, s.q, s.qd, s.qdd, RATED_PAYLOAD)).max(axis=0) / lim
    assert 0.99 <= ratio.max() <= 1.01


def test_missing_ruckig_says_how_to_install(kr16, monkeypatch):
    monkeypatch.setitem(sys.modules, "ruckig", None)
    with pytest.raises(ImportError, match="pip install ruckig"):
        point_to_point(kr16, Q0, Q0 + 0.1)
