"""Time-optimal timing (kr16kin.motion.timing) against analytic bounds, an independent torque
computation (bare-arm RNEA + the payload's Newton-Euler wrench through the flange Jacobian), finite
differences, and the velocity-scaled timing it must never be slower than."""

from __future__ import annotations

import logging

import numpy as np
import pinocchio as pin
import pytest

from kr16kin import Robot
from kr16kin.dynamics import RATED_PAYLOAD, Payload, joint_torques, simulate
from kr16kin.errors import InfeasibleTimingError, InputError
from kr16kin.motion.interpolation import JointTrajectory
from kr16kin.motion.limits import DEFAULT_RAMP_TIME, KR16_2_AXIS_SPEEDS_DEG_S, joint_limits
from kr16kin.motion.timing import time_optimal, velocity_scaled
from kr16kin.motion.tracking import track_path
from kr16kin.motion.verify import verify_trajectory
from kr16kin.study.demo import HOME, demo_paths

FAST = 1e3  # [rad/s^2] an acceleration limit that never binds on these paths: the torques do


@pytest.fixture(scope="module")
def tracks(kr16):
    out = {}
    for name, path in demo_paths(kr16).items():
        tr = track_path(kr16, path, 21, q_start=HOME)
        out[name] = (path, tr, [b for b in tr.branches if b.complete])
    return out


def independent_torques(robot, q, qd, qdd, payload):
    """RNEA of the bare arm plus J^T f, f the payload's wrench (f = I a + v x* I v, gravity as a base
    acceleration), all in the flange frame: no use of kr16kin.dynamics.model_with_payload."""
    m, d = robot.model, robot.model.createData()
    fid = m.getFrameId(robot.tip_link)
    inertia = pin.Inertia(payload.mass, payload.com, payload.inertia)
    out = np.empty_like(q)
    for k in range(len(q)):
        tau = pin.rnea(m, d, q[k], qd[k], qdd[k]).copy()
        pin.forwardKinematics(m, d, q[k], qd[k], qdd[k])
        pin.updateFramePlacements(m, d)
        v = pin.getFrameVelocity(m, d, fid, pin.LOCAL)
        a = pin.getFrameAcceleration(m, d, fid, pin.LOCAL)
        R = d.oMf[fid].rotation
        a_g = pin.Motion(a.linear - R.T @ m.gravity.linear, a.angular)
        f = inertia * a_g + v.cross(inertia * v)
        J = pin.computeFrameJacobian(m, d, q[k], fid, pin.LOCAL)
        out[k] = tau + J.T @ f.vector
    return out


def test_independent_torques_agree_with_joint_torques(kr16):
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.uniform(kr16.lower, kr16.upper, (5, 6)), rng.normal(0, 1, (5, 6)), rng.normal(0, 5, (5, 6))
    np.testing.assert_allclose(independent_torques(kr16, q, qd, qdd, RATED_PAYLOAD),
                               joint_torques(kr16, q, qd, qdd, RATED_PAYLOAD), atol=1e-8)


@pytest.mark.parametrize("path_name", ["line", "arc"])
def test_dense_torques_velocities_accelerations_within_limits(kr16, tracks, path_name):
    """Torques bind (fast acceleration limit): densely sampled, every limit holds within 1 %."""
    _, tr, done = tracks[path_name]
    b = next(b for b in done if b.name == "back/down/noflip")
    to = time_optimal(kr16, b.q, u_knots=tr.s, payload=RATED_PAYLOAD, acceleration_limits=FAST)
    t = np.unique(np.concatenate([np.linspace(0, to.duration, 5001), to.t_knots]))
    q, qd, qdd = to.evaluate(t)
    tau = independent_torques(kr16, q, qd, qdd, RATED_PAYLOAD)
    lim = to.limits
    torque_ratio = np.abs(tau).max(axis=0) / kr16.effort_limits
    assert torque_ratio.max() <= 1.01
    assert torque_ratio.max() >= 0.99, "the torque limit does not bind: the test would be vacuous"
    assert (np.abs(qd).max(axis=0) / lim.velocity).max() <= 1.01
    assert (np.abs(qdd).max(axis=0) / FAST).max() <= 1.01
    assert 1.0 <= to.stretch < 1.01


def test_derivatives_are_consistent(kr16, tracks):
    """qd and qdd are the time derivatives of q (central differences, away from the grid's kinks)."""
    _, tr, done = tracks["arc"]
    to = time_optimal(kr16, done[0].q, u_knots=tr.s, payload=RATED_PAYLOAD)
    t = np.linspace(0.01, to.duration - 0.01, 50)
    h = 1e-6
    _, qd0, qdd0 = to.evaluate(t)
    qp, qdp, _ = to.evaluate(t + h)
    qm, qdm, _ = to.evaluate(t - h)
    np.testing.assert_allclose((qp - qm) / (2 * h), qd0, atol=1e-6 * np.abs(qd0).max())
    fd = (qdp - qdm) / (2 * h)
    close = np.abs(fd - qdd0) <= 1e-4 * np.abs(qdd0).max()
    assert close.mean() > 0.9  # the path acceleration jumps at the grid points: a few samples straddle one
    np.testing.assert_allclose(to.evaluate([0.0, to.duration])[1], 0, atol=1e-12)  # rest to rest
    np.testing.assert_allclose(to.evaluate(to.t_knots)[0], done[0].q, atol=1e-9)  # through the knots


def test_trapezoid_bound_on_a_straight_joint_move(kr16):
    """Only velocity and acceleration limits on a straight line in joint space: T = 1/V + V/A exactly."""
    q0 = np.radians([10, -80, 95, 30, 40, -60])
    delta = np.array([0.8, -0.3, 0.5, 1.2, -0.7, 2.0])
    v = np.array([2.0, 2.0, 2.0, 5.0, 5.0, 8.0])
    a = np.array([6.0, 6.0, 6.0, 20.0, 20.0, 30.0])
    to = time_optimal(kr16, [q0, q0 + delta], velocity_limits=v, acceleration_limits=a, torque_limits=False)
    V, A = (v / np.abs(delta)).min(), (a / np.abs(delta)).min()  # bounds on du/dt, d2u/dt2 (u from 0 to 1)
    bound = 1 / V + V / A if V * V / A <= 1 else 2 / np.sqrt(A)
    assert to.duration == pytest.approx(bound, rel=1e-3)
    assert to.duration >= bound * (1 - 1e-9)


def test_velocity_bound_on_a_curved_path(kr16, tracks):
    """Accelerations free, no torques: T = integral of max_j |f_j'(u)| / v_j du (a lower bound that
    the time-optimal timing reaches up to the time to leave and regain rest in one grid stage)."""
    _, tr, done = tracks["arc"]
    b = done[0]
    to = time_optimal(kr16, b.q, u_knots=tr.s, acceleration_limits=1e6, torque_limits=False, gridpoints=2000)
    curve = JointTrajectory(b.q, "quintic", u_knots=tr.s, duration=1.0, timing="uniform")
    u = np.linspace(0, 1, 20001)
    speed = (np.abs(curve.evaluate(u)[1]) / kr16.velocity_limits).max(axis=1)
    bound = float(np.sum((speed[1:] + speed[:-1]) / 2 * np.diff(u)))
    assert bound * (1 - 1e-4) <= to.duration <= bound * (1 + 2e-3)
    assert all(x.startswith("velocity") for x in to.ratios.binding())


def test_payload_never_shortens_the_cycle(kr16, tracks):
    _, tr, done = tracks["arc"]
    for b in done:
        for acc in (None, FAST):
            t0 = time_optimal(kr16, b.q, u_knots=tr.s, payload=None, acceleration_limits=acc).duration
            t16 = time_optimal(kr16, b.q, u_knots=tr.s, payload=RATED_PAYLOAD, acceleration_limits=acc).duration
            assert t16 >= t0 * (1 - 1e-6), (b.name, acc)
    b = next(b for b in done if b.name == "back/down/noflip")
    t0 = time_optimal(kr16, b.q, u_knots=tr.s, payload=Payload(0.0), acceleration_limits=FAST).duration
    t16 = time_optimal(kr16, b.q, u_knots=tr.s, payload=RATED_PAYLOAD, acceleration_limits=FAST).duration
    assert t16 > 1.02 * t0  # where the torques bind, the payload costs time


def _random_paths(robot, n, seed=7):
    rng = np.random.default_rng(seed)
    mid = (robot.lower + robot.upper) / 2
    for _ in range(n):
        start = mid + rng.uniform(-0.5, 0.5, 6) * np.array([2, 0.5, 0.5, 2, 0.5, 2])
        steps = rng.normal(0, 0.08, (7, 6))
        yield np.vstack([start, start + np.cumsum(steps, axis=0)])


@pytest.mark.parametrize("acc", [None, FAST, 3.0])
def test_never_longer_than_velocity_scaled(kr16, tracks, acc):
    cases = [(b.q, tr.s) for _, tr, done in tracks.values() for b in done]
    cases += [(q, None) for q in _random_paths(kr16, 4)]
    for q, u in cases:
        vs = velocity_scaled(kr16, q, u_knots=u, payload=RATED_PAYLOAD, acceleration_limits=acc)
        s = vs.trajectory.sample(3001)
        r = np.abs(joint_torques(kr16, s.q, s.qd, s.qdd, RATED_PAYLOAD)).max(axis=0) / kr16.effort_limits
        assert r.max() <= 1 + 1e-3  # the comparison timing is itself within the limits
        to = time_optimal(kr16, q, u_knots=u, payload=RATED_PAYLOAD, acceleration_limits=acc)
        assert to.duration <= vs.trajectory.duration
        assert vs.stretch >= 1 and vs.trajectory.duration == pytest.approx(vs.paper.duration * vs.stretch)


def test_takes_the_place_of_a_joint_trajectory(kr16, tracks):
    """Verification and the forward simulation take the time-optimal trajectory unchanged."""
    path, tr, done = tracks["line"]
    to = time_optimal(kr16, done[0].q, u_knots=tr.s, payload=RATED_PAYLOAD)
    dev = verify_trajectory(kr16, path, to, 1000, knot_targets=tr.targets)
    ref = verify_trajectory(kr16, path, JointTrajectory(done[0].q, "quintic", u_knots=tr.s,
                                                        velocity_limits=kr16.velocity_limits), 1000)
    assert dev.max_position < 1e-6 and dev.knot_position.max() < 1e-9  # the same curve as the interpolation
    assert dev.max_position == pytest.approx(ref.max_position, rel=0.5)
    sim = simulate(kr16, to, payload=RATED_PAYLOAD, dt=1e-3, saturate=False)
    assert sim.tracking_error.max() < 2e-4  # the time-optimal acceleration jumps (bang-bang): PD + RK4 lag a little
    assert to.sample(7).q.shape == (7, 6) and to.time_at([0.0, 1.0])[-1] == pytest.approx(to.duration)


def test_limits_and_their_sources(kr16, caplog):
    lim = joint_limits(kr16)
    np.testing.assert_allclose(lim.velocity, np.radians(KR16_2_AXIS_SPEEDS_DEG_S))  # the URDF's = the table
    np.testing.assert_allclose(lim.acceleration, lim.velocity / DEFAULT_RAMP_TIME)
    assert lim.sources["velocity"] == ("URDF",) * 6 and lim.sources["effort"] == ("URDF",) * 6
    user = joint_limits(kr16, velocity_limits=1.0, acceleration_limits=np.arange(1, 7), torque_limits=False)
    assert user.effort is None and user.sources["acceleration"] == ("user",) * 6 and user.velocity[3] == 1.0
    text = kr16.urdf_text
    i = text.index('name="joint_a4"')
    j = text.index("velocity=", i)
    k = text.index('"', j + 10)
    no_speed = Robot(text[:j] + 'velocity="0' + text[k:])  # a URDF without the A4 speed
    with caplog.at_level(logging.WARNING, logger="kr16kin.motion.limits"):
        lim = joint_limits(no_speed)
    assert lim.velocity[3] == pytest.approx(np.radians(330)) and "KR 16-2" in lim.sources["velocity"][3]
    assert "joint_a4" in caplog.text
    j = text.index("effort=", i)
    k = text.index('"', j + 8)
    with pytest.raises(InputError, match="joint_a4"):
        joint_limits(Robot(text[:j] + 'effort="0' + text[k:]))


def test_errors(kr16, tracks):
    _, tr, done = tracks["line"]
    with pytest.raises(InfeasibleTimingError, match="A2.*gravity"):
        time_optimal(kr16, done[0].q, u_knots=tr.s, torque_limits=[1500, 50, 800, 150, 150, 80])
    with pytest.raises(InputError, match="do not move"):
        time_optimal(kr16, [HOME, HOME, HOME])
    with pytest.raises(InputError, match="gridpoints"):
        time_optimal(kr16, done[0].q, gridpoints=3)
    with pytest.raises(InputError, match="velocity_limits"):
        time_optimal(kr16, done[0].q, velocity_limits=[1, 1, 1, 1, 1, -1])
    with pytest.raises(InputError, match="not finite"):
        time_optimal(kr16, np.vstack([done[0].q, np.full(6, np.nan)]))
