"""One labelling rule for every solver, on the hard cases; the stretched elbow keeps both roots.

Hypothesis draws configurations at the label boundaries (A3 at and within 1e-17 .. 2e-6 rad
of the stretched and folded arm, the wrist point on the A1 axis, A5 at and near 0). For each,
the closed form's solutions (single pose, raw branches and every winding) carry exactly the
labels :func:`label_branches` gives them; the solution equal to the generating ``q`` (to
rounding) has ``q``'s label; the numeric solver, converged onto ``q``, labels it the same.
The Bees Algorithm labels through the same function (one seeded run).

The stretched-elbow case of issue 12: a pose made at A3 = phi + 1e-6 has the two solutions
phi +- 1e-6 (ssik finds them); both come back, each reproducing the pose.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import brentq

from kr16kin.ik import elbow_angle, label_branches
from kr16kin.ik.result import _geometry, wrist_points
from kr16kin.tolerances import TOL


def wrapped(a):
    return np.pi - np.mod(np.pi - np.asarray(a), 2 * np.pi)


# at and around the boundaries, and on both sides of the tie band (TOL.label_tie = 1e-7), away from its edge
TINY = [0.0, 1e-17, -1e-17, 6e-17, -6e-17, 1e-15, -1e-15, 1e-13, -1e-13, 1e-9, -1e-9, 9e-8, -9e-8, 1.1e-7, -1.1e-7,
        1.4e-6, -1.4e-6]


def _wrist_on_a1(robot, q):
    """``q`` with A2 moved so that the wrist point lies on the A1 axis (w . forward = 0), or None."""
    f = _geometry(robot).forward

    def side(a2):
        x = q.copy()
        x[1] = a2
        return float(wrist_points(robot, x)[0] @ f)

    grid = np.linspace(robot.lower[1], robot.upper[1], 41)
    vals = [side(a) for a in grid]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
        if fa * fb < 0:
            out = q.copy()
            out[1] = brentq(side, a, b, xtol=1e-16)
            return out
    return None


@st.composite
def hard_q(draw):
    u = np.array(draw(st.lists(st.floats(0.05, 0.95), min_size=6, max_size=6)))
    kind = draw(st.sampled_from(["stretched", "folded", "wrist_on_a1", "a5_zero", "all"]))
    return u, kind, draw(st.sampled_from(TINY)), draw(st.sampled_from(TINY))


def _make(robot, u, kind, d1, d2):
    q = robot.lower + u * (robot.upper - robot.lower)
    phi = elbow_angle(robot)
    if kind in ("stretched", "all"):
        q[2] = phi + d1
    if kind == "folded":
        q[2] = wrapped(phi + np.pi + d1)
    if kind in ("a5_zero", "all"):
        q[4] = d2
    if kind in ("wrist_on_a1", "all"):
        q = _wrist_on_a1(robot, q)
    return q


def _codes(branches):
    return [64 * b.status + b.turn for b in branches]


@given(hard_q())
def test_every_closed_form_solution_carries_label_branches_labels(kr16, case):
    q = _make(kr16, *case)
    if q is None:
        return
    T = kr16.fk(q)
    for limits in (True, False) if kr16.within_limits(q) else (False,):  # (the folded arm is beyond A3's range)
        r = kr16.ik(T, q_seed=q, limits=limits)
        assert len(r) > 0 and r.success
        assert _codes(r.branches) == _codes(label_branches(kr16, r.solutions))
        d = np.abs(wrapped(r.solutions - q) if not limits else r.solutions - q).max(1)
        if d.min() < 1e-9:  # q itself (to rounding) is a solution: same label as q
            assert r.branches[int(np.argmin(d))].name == label_branches(kr16, q)[0].name
    # ties: q moved by rounding along the boundary coordinate keeps its label
    for j in (1, 2, 4):
        for e in (-4e-16, 4e-16):
            x = q.copy()
            x[j] += e
            assert label_branches(kr16, x)[0].name == label_branches(kr16, q)[0].name


@given(hard_q())
def test_numeric_solver_labels_its_answer_as_the_closed_form_does(kr16, case):
    q = _make(kr16, *case)
    if q is None:
        return
    T = kr16.fk(q)
    r = kr16.ik(T, solver="numeric", q_seed=q + 1e-4, seed=0)
    assert _codes(r.branches) == _codes(label_branches(kr16, r.solutions))
    if r.success and np.abs(r.solutions[0] - q).max() < 1e-9:
        a = kr16.ik(T, q_seed=q)
        k = int(np.argmin(np.abs(a.solutions - r.solutions[0]).max(1)))
        assert a.branches[k].name == r.branches[0].name


def test_bees_labels_through_the_same_rule(kr16):
    q = kr16.lower + 0.4 * (kr16.upper - kr16.lower)
    q[2] = elbow_angle(kr16) + 1e-9
    T = kr16.fk(q)
    r = kr16.ik(T, solver="bees", polish=True, seed=3)
    assert len(r) and _codes(r.branches) == _codes(label_branches(kr16, r.solutions))


def test_the_band_that_disagreed(kr16):
    """Issue 12: with A3 within 1.4e-6 of phi, ``ik`` said down and label_branches up (100% of
    cases); with the wrist on A1, 224 of 1600 raw solutions had different front/back labels."""
    rng = np.random.default_rng(3)
    phi, n = elbow_angle(kr16), 0
    for k in range(200):
        q = kr16.lower + rng.uniform(0.05, 0.95, 6) * (kr16.upper - kr16.lower)
        q[2] = phi + rng.uniform(-2e-6, 2e-6)
        if k % 2:
            q = _wrist_on_a1(kr16, q)
            if q is None:
                continue
        r = kr16.ik(kr16.fk(q), limits=False)
        assert _codes(r.branches) == _codes(label_branches(kr16, r.solutions))
        n += len(r)
    assert n > 600


def test_wrist_point_is_where_axis_5_passes_nearest_axis_4(kr16):
    """Against the geometry of the family derivation: the OPW wrist centre (A4/A5 intersection)."""
    from kr16kin.ik.closed_form.detect import zero_geometry
    from kr16kin.ik.closed_form.family import closest_points

    g = zero_geometry(kr16)
    a, b, d = closest_points(g.points[3], g.axes[3], g.points[4], g.axes[4])
    import pinocchio as pin

    data = kr16.model.createData()
    pin.forwardKinematics(kr16.model, data, np.zeros(6))
    w = kr16.T_base_world @ data.oMi[1].homogeneous @ np.r_[wrist_points(kr16, np.zeros(6))[0], 1.0]
    assert d < 1e-12 and np.linalg.norm(w[:3] - b) < 1e-12


@pytest.mark.parametrize("delta", [1e-6, -1e-6, 3e-7])
def test_stretched_elbow_keeps_both_roots(kr16, delta):
    import ssik

    phi = elbow_angle(kr16)
    q = np.array([0.3, -0.9, phi + delta, 0.4, 0.8, -0.2])
    T = kr16.fk(q)
    r = kr16.ik(T)
    near = np.abs(r.solutions[:, 2] - phi) < 1e-5
    a3 = np.sort(np.unique(np.round(r.solutions[near, 2] - phi, 12)))
    np.testing.assert_allclose(a3, [-abs(delta), abs(delta)], atol=1e-9)  # phi +- delta, both
    assert r.position_residuals.max() < 1e-14 and r.orientation_residuals.max() < 1e-13
    assert (np.abs(r.solutions - q).max(1) < 1e-9).any()
    if abs(delta) >= 1e-6:  # ssik keeps the two roots apart from 1e-6 on (it merges 3e-7, we do not)
        m = ssik.Manipulator.from_urdf(str(kr16.urdf_path), base="base_link", ee="tool0")
        S = np.array([s.q for s in m.solve(T)])
        assert len(S) == len(r)
        d = np.abs(r.solutions[:, None] - S[None]).max(-1)
        assert d.min(1).max() < 1e-6 and d.min(0).max() < 1e-6
    # merged only below the duplicate tolerance: a pose at phi + 1e-9 gives one elbow solution
    q[2] = phi + 1e-9
    r = kr16.ik(kr16.fk(q))
    near = np.abs(r.solutions[:, 2] - phi) < 1e-5
    assert len(np.unique(np.round(r.solutions[near, 2], 7))) == 1 and 2 * 1e-9 < TOL.duplicate


def test_numpy_twin_of_the_compiled_rule_on_the_hard_cases(kr16):
    """Chains with mimic joints are labelled by a numpy twin of the compiled rule (the compiled
    chain holds 6 rows): on the hard cases both give the same codes."""
    from kr16kin.ik.chain_kernels import chain_constants, labels
    from kr16kin.ik.result import _label_codes

    rng = np.random.default_rng(9)
    Q = []
    for kind in ("stretched", "folded", "wrist_on_a1", "a5_zero", "all"):
        for d1, d2 in zip(rng.choice(TINY, 12), rng.choice(TINY, 12)):
            q = _make(kr16, rng.uniform(0.05, 0.95, 6), kind, d1, d2)
            if q is not None:
                Q.append(q)
    Q = np.ascontiguousarray(Q)
    compiled = np.empty(len(Q), np.int64)
    labels(chain_constants(kr16), Q, compiled)
    assert len(Q) >= 48 and (_label_codes(kr16, Q) == compiled).all()
