"""The load-time proofs of a closed-form family and the residual check of every answer.

A family is used only on a model it reproduces: check 8 (the family model's FK against the
robot's, on a sample) and check 9 (the compiled inverse returns each sample pose's generating
configuration). Both are shown to refuse a family whose derived constants are wrong (the
UR wrist-point sign bug of issue 12, re-introduced on purpose), with the measured error.
A branch that does not reproduce its target is never returned, single or batched.
"""

from __future__ import annotations

import numpy as np
import pytest
from variants import canonical, ros_industrial_frames, urdf

from kr16kin import Robot
from kr16kin.errors import KinematicsError
from kr16kin.ik.closed_form import ur
from kr16kin.ik.closed_form.detect import detect
from kr16kin.ik.closed_form.solver import AnalyticSolver


@pytest.fixture(scope="module")
def ur5_rosi(tmp_path_factory):
    """A UR5 in the ROS-Industrial layout (joint 6 at the flange), from the published DH table."""
    d = tmp_path_factory.mktemp("ur5")
    _, g = canonical("ur5", d)
    path = d / "ur5_rosi.urdf"
    path.write_text(urdf(g, ros_industrial_frames(g)))
    return Robot.from_urdf(path, base="base_link", tip="tool0")


def test_ur_wrist_point_and_dh_lengths_on_the_ros_industrial_layout(ur5_rosi):
    # published UR5 DH: d1 0.089159, a2 0.425, a3 0.39225, d4 0.10915, d5 0.09465, d6 0.0823
    p = ur5_rosi.family.params
    np.testing.assert_allclose([p.d1, p.a2, p.a3, p.d4, p.d5, p.d6],
                               [0.089159, 0.425, 0.39225, 0.10915, 0.09465, 0.0823], atol=1e-12)
    assert ur5_rosi.family.kind == "ur" and not ur5_rosi.family.refined


def _buggy_fields(params):
    """The kernel constants with the wrist point of the old sign bug (W0 moved by -2 t6 along axis 6)."""
    f = ur.kernel_fields(params)
    h5, h6, p = params.axes[4], params.axes[5], params.points
    w56 = np.cross(h5, h6)
    t6 = float(np.cross(p[4] - p[5], h5) @ w56 / (w56 @ w56))  # the old formula
    W0_bug = p[5] + t6 * h6
    RM, tM = params.tip_zero[:3, :3], params.tip_zero[:3, 3]
    f["w_tip"] = RM.T @ (W0_bug - tM)
    return f


def test_check_9_refuses_an_inverse_with_wrong_constants(ur5_rosi, monkeypatch):
    from dataclasses import replace

    bad = replace(ur.FAMILY, kernel_fields=_buggy_fields)
    monkeypatch.setattr("kr16kin.ik.closed_form.detect.FAMILIES", (bad,))
    with pytest.raises(KinematicsError, match=r"check 9 failed.*nearest valid branch inf rad away"):
        AnalyticSolver(ur5_rosi)


def test_check_8_refuses_a_family_model_that_does_not_reproduce_fk(ur5_rosi, monkeypatch):
    from dataclasses import replace

    def derive_wrong(g, tol):
        params, B, E = ur.derive(g, tol)
        pts = params.points.copy()
        pts[1] += 0.05 * params.axes[0]  # axis 2 moved 5 cm up axis 1
        return replace(params, points=pts), B, E

    monkeypatch.setattr("kr16kin.ik.closed_form.detect.FAMILIES", (replace(ur.FAMILY, derive=derive_wrong),))
    with pytest.raises(KinematicsError, match=r"check 8 failed.*measured (0\.\d+) m") as exc:
        detect(ur5_rosi)
    import re

    assert 0.05 <= float(re.search(r"measured (0\.\d+) m", str(exc.value)).group(1)) <= 0.1  # moved 5 cm, swung


def test_checks_report_their_cost_and_snap(kr16):
    fam = kr16.family
    assert fam.check_time_s > 0  # measured (tools/bench_ik.py reports it)
    assert fam.snap.position < 1e-14 and fam.snap.orientation < 1e-14 and not fam.refined
    assert "exact" in fam.describe()
    d = fam.as_dict()
    assert d["kind"] == "opw" and d["refined"] is False and d["snap_position_m"] == fam.snap.position


def test_wrong_branches_are_never_returned(ur5_rosi):
    """Residuals are measured in the kernel: with the old wrong wrist point put back into the
    kernel's constants after the load-time checks, no branch reproduces its target, and none is
    returned (batched: not valid, NaN; single: dropped, and the message says so)."""
    from kr16kin.ik.closed_form import ur_kernel

    s = AnalyticSolver(ur5_rosi)
    c = s._c.copy()
    c[ur_kernel.LAYOUT.at.w_tip] = _buggy_fields(s.family.params)["w_tip"]
    s._c = c
    q = np.random.default_rng(5).uniform(ur5_rosi.lower, ur5_rosi.upper, (50, 6))
    T = ur5_rosi.fk_batch(q)
    b = s.solve_batch(T)
    assert not b.valid.any() and np.isnan(b.solutions).all() and not b.within_limits.any()
    assert np.nanmin(b.position_residuals) > 1e-3  # the bug put solutions 0.13-0.6 m off
    n_dropped = 0
    for t in T[:20]:
        r = s.solve(t)
        assert len(r) == 0 and not r.success  # (the bug also called some reachable poses out of reach)
        assert r.info["dropped"] == r.info["geometric_branches"]
        if r.info["dropped"]:
            n_dropped += 1
            assert "do not reproduce the target" in r.message
    assert n_dropped >= 5


def test_batch_residuals_are_the_robot_chain_residuals(kr16):
    """On OPW arms ik_batch measures each slot through the OPW model's FK (check 8 proved it equal
    to the robot's): the residuals it reports are those of Pinocchio FK of the returned q, also
    at singular and near-stretched configurations, with a tool frame."""
    tool = np.eye(4)
    tool[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    tool[:3, 3] = (0.02, -0.01, 0.25)
    robot = kr16.with_tool(tool)
    rng = np.random.default_rng(6)
    q = rng.uniform(robot.lower, robot.upper, (600, 6))
    q[:100, 4] = 0.0
    q[100:200, 2] = -2.99 * np.pi / 180 + rng.normal(0, 1e-6, 100)
    T = robot.fk_batch(q)
    T[200:300, :3, 3] += rng.normal(0, 1e-3, (100, 3))  # off the generating configurations
    b = robot.ik_batch(T)
    F = robot.fk_batch(b.solutions[b.valid])
    Tv = np.repeat(T[:, None], 8, 1)[b.valid]
    pos = np.linalg.norm(F[:, :3, 3] - Tv[:, :3, 3], axis=1)
    np.testing.assert_allclose(b.position_residuals[b.valid], pos, rtol=0, atol=2e-15)
    assert b.valid.any(axis=1).all() and (b.position_residuals[b.valid] <= 1e-9).all()


def test_batch_residual_of_a_slot_clipped_onto_a_limit_is_measured_afresh(kr16):
    """A branch that leaves a joint limit by less than ``TOL.limit`` is clipped onto it: its
    slot then holds a value its derivation did not produce, and the reported residual must be
    that of the clipped configuration (Pinocchio FK: about 1e-11 m here), not the derived
    one's (rounding, 1e-16)."""
    from kr16kin.tolerances import TOL

    rng = np.random.default_rng(11)
    q = rng.uniform(kr16.lower, kr16.upper, (40, 6))
    over = 0.5 * TOL.limit
    q[:20, 1] = kr16.upper[1] + over  # A2 (range under one turn): no winding brings it inside
    q[20:, 2] = kr16.lower[2] - over
    T = kr16.fk_batch(q)
    b = kr16.ik_batch(T)
    ok = b.valid & b.within_limits
    F = kr16.fk_batch(b.solutions[ok])
    pos = np.linalg.norm(F[:, :3, 3] - np.repeat(T[:, None], 8, 1)[ok][:, :3, 3], axis=1)
    np.testing.assert_allclose(b.position_residuals[ok], pos, rtol=0, atol=2e-15)
    d = b.solutions - q[:, None]
    hit = np.abs(d - 2 * np.pi * np.round(d / (2 * np.pi))).max(axis=2) < 1e-9  # the generating configuration (mod 2 pi)
    assert hit.sum(axis=1).min() >= 1  # every generating configuration is returned, clipped onto its limit
    at_limit = b.solutions[hit]
    assert (np.isclose(at_limit[:20, 1], kr16.upper[1], rtol=0, atol=0)).all()
    assert (b.position_residuals[hit] > 1e-13).all() and (b.position_residuals[hit] <= TOL.position).all()


@pytest.mark.parametrize("arm", ["kr16", "ur5_rosi"])
def test_kernels_read_every_tolerance_from_their_constants(arm, request):
    """Every tolerance of ``TOL`` is a named field of the kernels' constant vector, with TOL's
    value (none hand-copied into a kernel): tightening the position tolerance in that vector
    alone makes the same kernels drop every branch, single and batched."""
    from kr16kin.tolerances import TOL

    robot = request.getfixturevalue(arm)
    s = AnalyticSolver(robot)
    layout = s.family.type.kernels()[0]
    for name, value in TOL.fields().items():
        if name != "tol_label_tie" and not (name == "tol_reach" and s.family.refined):
            assert float(layout.get(s._c, name)) == value, name
    assert float(layout.get(s._c, "tol_label_tie")) == TOL.label_tie
    q = np.random.default_rng(3).uniform(robot.lower, robot.upper, (20, 6))
    T = robot.fk_batch(q)
    assert s.solve_batch(T).valid.any(axis=1).all()
    s._c = s._c.copy()
    s._c[layout.at.tol_position] = -1.0  # no residual passes (some are exactly 0)
    b = s.solve_batch(T)
    assert not b.valid.any() and (b.position_residuals[~np.isnan(b.position_residuals)] > 0).any()
    r = s.solve(T[0])
    assert len(r) == 0 and "do not reproduce the target" in r.message
    with pytest.raises(ValueError, match="missing"):
        layout.pack(tol_position=1.0)


def test_ur_ros_industrial_wrist_singular_poses_are_all_exact(ur5_rosi):
    """At A5 = 0 on the ROS-Industrial layout (where the sign bug returned 128 wrong solutions of
    256 with success=True): every returned solution reproduces the target by Pinocchio's FK, and
    with the generating configuration as seed (it fixes the free A6) that configuration is found."""
    rng = np.random.default_rng(8)
    q = rng.uniform(ur5_rosi.lower, ur5_rosi.upper, (8, 6))
    q[:, 4] = 0.0
    for qk in q:
        T = ur5_rosi.fk_pinocchio(qk)
        r = ur5_rosi.ik(T, q_seed=qk)
        assert r.success and len(r) > 0
        err = max(float(np.linalg.norm(ur5_rosi.fk_pinocchio(s)[:3, 3] - T[:3, 3])) for s in r.solutions)
        assert err < 1e-9
        d = np.abs(np.pi - np.mod(np.pi - (r.solutions - qk), 2 * np.pi)).max(1)
        assert d.min() < 1e-6
