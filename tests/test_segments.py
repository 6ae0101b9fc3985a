"""kr16kin.motion.segments (a planned path timed segment by segment) and the viewer's plan input, against
analytic facts: the motion is at each waypoint at its arrival time, at rest there, on the straight segment
between, its velocities the finite differences of its positions, within the URDF's velocity limits."""

from __future__ import annotations

import numpy as np
import pytest

from kr16kin.dynamics import RATED_PAYLOAD
from kr16kin.errors import InputError
from kr16kin.motion.segments import time_segments
from kr16kin.plan import PlanResult

P = np.radians([[0, -90, 90, 0, 90, 0], [40, -70, 80, 30, 60, -20], [60, -100, 110, -10, 45, 90]])


@pytest.fixture(scope="module")
def timed(kr16):
    return time_segments(kr16, P, payload=RATED_PAYLOAD)


def test_at_every_waypoint_at_rest_on_the_straight_segments(kr16, timed):
    assert len(timed.segments) == 2 and timed.t_knots[0] == 0 and np.all(np.diff(timed.t_knots) > 0)
    q, qd, _ = timed.evaluate(timed.t_knots)
    np.testing.assert_allclose(q, P, atol=1e-12)
    assert np.abs(qd).max() < 1e-9
    s = timed.sample(2001)
    for k, (a, b) in enumerate(zip(P[:-1], P[1:])):
        m = (s.t >= timed.t_knots[k]) & (s.t <= timed.t_knots[k + 1])
        u = (s.q[m] - a) @ (b - a) / ((b - a) @ (b - a))
        np.testing.assert_allclose(s.q[m], a + u[:, None] * (b - a), atol=1e-9)  # on the segment
        assert np.all(np.diff(u) >= -1e-12)  # forwards only
    dt = np.diff(s.t)
    fd = np.diff(s.q, axis=0) / dt[:, None]
    mid = 0.5 * (s.qd[1:] + s.qd[:-1])
    assert np.abs(fd - mid).max() < 2e-2 * np.abs(s.qd).max()  # qd is the derivative of q
    assert np.all(np.abs(fd) <= kr16.velocity_limits * (1 + 1e-3))
    assert timed.peak_ratio <= 1 + 1e-6 and timed.duration == pytest.approx(sum(x.duration for x in timed.segments))
    assert "stopping at each of 3 waypoints" in timed.summary()


def test_bad_waypoints(kr16):
    with pytest.raises(InputError, match="same configuration"):
        time_segments(kr16, P[[0, 1, 1]])
    with pytest.raises(InputError, match=r"\(N >= 2, 6\)"):
        time_segments(kr16, P[:1])


def test_viewer_plan_input(kr16, timed):
    """show_plan's time law: waypoints with times run at constant speed per segment; a timed trajectory keeps
    its own; a plan without a path is refused with its reason."""
    from kr16kin.viz.animation import plan_motion

    m = plan_motion(kr16, P, times=[0.0, 1.0, 3.0], max_frames=50)
    assert set(m.t_knots) <= set(m.t) and not m.timed
    at = np.interp(2.0, m.t, m.q[:, 0])
    assert at == pytest.approx(P[1, 0] + 0.5 * (P[2, 0] - P[1, 0]))
    v = plan_motion(kr16, P, max_frames=50)  # at the velocity limits: the slowest joint sets each segment
    np.testing.assert_allclose(np.diff(v.t_knots), (np.abs(np.diff(P, axis=0)) / kr16.velocity_limits).max(1))
    w = plan_motion(kr16, timed, max_frames=50)
    np.testing.assert_allclose(w.q[np.searchsorted(w.t, timed.t_knots)], P, atol=1e-12)
    with pytest.raises(InputError, match="no path to show: no path found"):
        plan_motion(kr16, PlanResult(False, np.zeros((0, 6)), "no path found within the time limit of 1 s", 1.0))
    with pytest.raises(InputError, match="timed already"):
        plan_motion(kr16, timed, times=[0, 1, 2])
    with pytest.raises(InputError):
        plan_motion(kr16, P, times=[0.0, 2.0, 1.0])
