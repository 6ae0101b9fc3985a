"""The UR-family closed form (kr16kin.ik.closed_form.ur) on example-robot-data's UR3, UR5 and UR10.

Checked against independent references: Universal Robots' published DH tables (derived
parameters), Pinocchio (forward), FK round trips and the generating configuration
(inverse), and eaik's IK-Geo solver (the same branch set).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from arms import UR_DH, UR_FILES, erd_file
from hypothesis import given
from hypothesis import strategies as st

from kr16kin import Robot
from kr16kin.errors import KinematicsError
from kr16kin.ik.closed_form import ur
from kr16kin.ik.closed_form.detect import zero_geometry
from kr16kin.ik.registry import solver_for
from kr16kin.ik.result import wrap_angle
from kr16kin.tolerances import TOL

URS = list(UR_FILES)


def params_of(robot: Robot) -> ur.URParameters:
    return ur.derive(zero_geometry(robot), TOL.geometry)[0]


def compiled(robot: Robot, T: np.ndarray, q1_free: float = 0.0, q6_free: float = 0.0):
    """The compiled raw inverse (``ur_kernel.raw``, what robot.ik and ik_batch run) pose by pose:
    ``(Q (N, 8, 6), singular (N, 8))`` for tip poses ``T`` of a robot without tool."""
    from kr16kin.ik.closed_form import ur_kernel

    c = solver_for(robot, "analytic")._c
    Q, S = np.empty((len(T), 8, 6)), np.empty((len(T), 8), bool)
    v = np.empty(8, bool)
    for k, t in enumerate(np.ascontiguousarray(T)):
        ur_kernel.raw(c, t, q1_free, q6_free, Q[k], v, S[k])
    return Q, S


@pytest.fixture(scope="module", params=URS)
def arm(request) -> tuple[str, Robot, ur.URParameters]:
    robot = Robot.from_urdf(erd_file(UR_FILES[request.param]))
    return request.param, robot, params_of(robot)


@pytest.fixture(scope="module")
def ur5() -> tuple[Robot, ur.URParameters]:
    robot = Robot.from_urdf(erd_file("ur5_robot.urdf"))
    return robot, params_of(robot)


def _poses_error(params: ur.URParameters, Q: np.ndarray, T: np.ndarray) -> np.ndarray:
    """``(N, 8)`` max entry error of forward(branch) vs the target, NaN for missing branches."""
    ok = ~np.isnan(Q[..., 0])
    F = ur.forward(params, np.where(ok[..., None], Q, 0.0).reshape(-1, 6)).reshape(*Q.shape[:2], 4, 4)
    return np.where(ok, np.abs(F - T[:, None]).max(axis=(2, 3)), np.nan)


def test_derived_parameters_are_the_published_dh_tables(arm):
    name, _, p = arm
    d1, a2, a3, d4, d5, d6 = UR_DH[name]
    got = (p.d1, p.a2, p.a3, p.d4, p.d5, p.d6)
    np.testing.assert_allclose(got, (d1, abs(a2), abs(a3), d4, d5, d6), atol=1e-12)
    assert np.array_equal(p.offsets, np.zeros(6)) and set(p.signs) <= {-1.0, 1.0}


def test_forward_agrees_with_pinocchio(arm):
    _, robot, p = arm
    q = np.random.default_rng(1).uniform(robot.lower, robot.upper, (300, 6))
    assert np.abs(ur.forward(p, q) - robot.fk(q)).max() < 1e-12
    assert np.abs(ur.forward(p, q[0]) - robot.fk_pinocchio(q[0])).max() < 1e-12


def test_inverse_round_trip_on_1000_configurations(arm):
    _, robot, p = arm
    q = np.random.default_rng(2).uniform(robot.lower, robot.upper, (1000, 6))
    T = robot.fk(q)
    Q, _ = compiled(robot, T)
    assert Q.shape == (1000, 8, 6)
    err = _poses_error(p, Q, T)
    found = ~np.isnan(err)
    assert found.sum(1).min() >= 2  # coverage: never an empty answer for a reachable pose
    assert np.nanmax(err) < 1e-10
    # the generating configuration is among the branches (mod 2 pi)
    dq = np.abs(wrap_angle(Q - q[:, None])).max(-1)
    assert np.nanmin(dq, axis=1).max() < 1e-10
    # all branches are distinct configurations (no branch duplicated at generic poses)
    i, j = np.triu_indices(8, 1)
    d = np.abs(wrap_angle(Q[:, i] - Q[:, j])).max(-1)
    assert np.nanmin(d) > 1e-6


def test_branch_set_equals_eaik(ur5, tmp_path):
    """Same number of solutions and the same set mod 2 pi as eaik (IK-Geo), an independent solver."""
    import xml.etree.ElementTree as ET

    from eaik.IK_URDF import UrdfRobot

    robot, p = ur5
    # eaik's URDF reader (urchin >= 0.0.31) resolves every package:// mesh and fails without a ROS
    # package path; it needs the kinematics only, so it reads the file without its shapes
    tree = ET.parse(erd_file("ur5_robot.urdf"))
    for link in tree.getroot().iter("link"):
        for shape in link.findall("visual") + link.findall("collision"):
            link.remove(shape)
    tree.write(tmp_path / "ur5_kinematics.urdf")
    e = UrdfRobot(str(tmp_path / "ur5_kinematics.urdf"))
    E = np.linalg.inv(e.fwdKin(np.zeros(6))) @ robot.fk(np.zeros(6))  # eaik end frame -> tool0
    q = np.random.default_rng(3).uniform(robot.lower, robot.upper, (60, 6))
    T = robot.fk(q)
    Q, _ = ur.inverse(p, T)
    for k in range(len(q)):
        sol = e.IK(T[k] @ np.linalg.inv(E))
        theirs = np.asarray(sol.Q)[~np.asarray(sol.is_LS)]
        ours = Q[k][~np.isnan(Q[k, :, 0])]
        assert len(ours) == len(theirs)
        d = np.abs(wrap_angle(ours[:, None] - theirs[None])).max(-1)
        assert d.min(1).max() < 1e-8 and d.min(0).max() < 1e-8


@pytest.mark.parametrize("joint, value", [(4, 0.0), (4, np.pi), (2, 0.0), (2, np.pi)])
def test_singular_configurations_keep_a_representative(ur5, joint, value):
    """Wrist (q5 = 0, pi: axis 6 parallel to axes 2-4), stretched and folded elbow."""
    robot, p = ur5
    q = np.random.default_rng(4).uniform(-3, 3, (20, 6))
    q[:, joint] = value
    T = robot.fk(q)
    Q, sing = ur.inverse(p, T, qw_free=0.4)
    err = _poses_error(p, Q, T)
    assert (~np.isnan(err)).sum(1).min() >= 1 and np.nanmax(err) < 1e-10
    assert np.all(np.isnan(Q) == np.isnan(Q[..., :1]))  # a branch is all NaN or all finite
    assert sing[~np.isnan(err)].reshape(-1).any()
    if joint == 4:
        # a continuum: the caller's q6 is kept where the elbow then reaches, another q6 otherwise
        flagged = sing & ~np.isnan(err)
        kept = np.isclose(Q[..., 5], 0.4, atol=1e-12) & flagged
        assert kept.any(axis=1).sum() >= len(q) // 2
        assert flagged.any(axis=1).all()


def test_zero_pose_is_solved(ur5):
    """q = 0 is wrist-singular and stretched at once."""
    robot, p = ur5
    T = robot.fk(np.zeros(6))[None]
    Q, sing = ur.inverse(p, T)
    err = _poses_error(p, Q, T)
    assert np.nanmax(err) < 1e-10 and sing[~np.isnan(err)].all()
    assert np.nanmin(np.abs(wrap_angle(Q[0])).max(-1)) < 1e-6


def test_shoulder_singular_pose(ur5):
    """Wrist point at distance d4 from axis 1: both q1 roots meet."""
    from scipy.spatial.transform import Rotation

    robot, p = ur5
    h1, n = p.axes[0], p.axes[1]
    M = p.tip_zero
    w_tip = M[:3, :3].T @ (p.wrist_point - M[:3, 3])
    R = Rotation.random(5, random_state=6).as_matrix()
    W = p.points[0] + (n @ (p.wrist_point - p.points[0])) * n + 0.3 * h1
    T = np.tile(np.eye(4), (5, 1, 1))
    T[:, :3, :3] = R
    T[:, :3, 3] = W - R @ w_tip
    Q, sing = ur.inverse(p, T)
    err = _poses_error(p, Q, T)
    assert (~np.isnan(err)).sum(1).min() >= 1 and np.nanmax(err) < 1e-10
    assert sing[~np.isnan(err)].all()


def test_unreachable_pose_gives_nan_not_error(ur5):
    robot, p = ur5
    T = robot.fk(np.zeros(6))
    T[:3, 3] = (3.0, 0.0, 0.5)
    assert np.isnan(ur.inverse(p, T)[0]).all() and np.isnan(compiled(robot, T[None])[0]).all()


def test_mounted_base_and_other_tip(tmp_path):
    """A tilted, shifted mount and the ee_link tip: the fixed frames are folded in exactly."""
    text = erd_file("ur10_robot.urdf").read_text()
    old = '<origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.0"/>\n  </joint>\n</robot>'
    assert old in text
    text = text.replace(old, '<origin rpy="0.3 -0.2 1.1" xyz="0.4 -0.1 0.7"/>\n  </joint>\n</robot>')
    path = tmp_path / "ur10_mounted.urdf"
    path.write_text(text)
    robot = Robot.from_urdf(path, tip="ee_link")
    p = params_of(robot)
    q = np.random.default_rng(7).uniform(robot.lower, robot.upper, (300, 6))
    T = robot.fk(q)
    Q, _ = compiled(robot, T)
    assert np.nanmax(_poses_error(p, Q, T)) < 1e-10
    assert np.nanmin(np.abs(wrap_angle(Q - q[:, None])).max(-1), axis=1).max() < 1e-10
    assert p.d4 == pytest.approx(UR_DH["ur10"][3], abs=1e-12)


@given(st.lists(st.floats(-2 * np.pi, 2 * np.pi), min_size=6, max_size=6))
def test_property_round_trip(ur5, q):
    robot, p = ur5
    q = np.array(q)
    T = robot.fk(q)[None]
    Q, sing = ur.inverse(p, T)
    err = _poses_error(p, Q, T)
    assert (~np.isnan(err)).any() and np.nanmax(err) < 1e-9


def _edited_ur5(tmp_path, old: str, new: str) -> Robot:
    text = erd_file("ur5_robot.urdf").read_text()
    assert old in text
    path = tmp_path / "ur5_edited.urdf"
    path.write_text(text.replace(old, new, 1))
    return Robot.from_urdf(path)


def test_refusals_name_the_failed_check(kr16, tmp_path):
    with pytest.raises(KinematicsError, match=r"axes 2, 3, 4 are not parallel.*axis 4 \(measured 90 deg"):
        params_of(kr16)
    tilted = _edited_ur5(tmp_path, '<origin rpy="0.0 0.0 0.0" xyz="0.0 0.093 0.0"/>',
                         '<origin rpy="0.1 0.0 0.0" xyz="0.0 0.093 0.0"/>')
    with pytest.raises(KinematicsError, match=r"axis 5 is not perpendicular to axis 4.*measured 95\.7296 deg"):
        params_of(tilted)
    apart = _edited_ur5(tmp_path, '<origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.09465"/>',
                        '<origin rpy="0.0 0.0 0.0" xyz="0.02 0.0 0.09465"/>')
    with pytest.raises(KinematicsError, match=re.escape("axes 5 and 6 do not meet: distance between them (measured 0.02 m")):
        params_of(apart)


def test_compiled_kernel_matches_the_numpy_reference(arm):
    """``ur_kernel.raw`` (compiled) and ``inverse`` (numpy, the readable derivation): same branches,
    same missing ones, same singular flags, on generic and on singular configurations."""
    _, robot, p = arm
    rng = np.random.default_rng(8)
    q = rng.uniform(robot.lower, robot.upper, (600, 6))
    q[:100, 4] = rng.choice([0.0, np.pi], 100)  # wrist singular
    q[100:200, 2] = rng.choice([0.0, np.pi], 100)  # elbow stretched / folded
    T = robot.fk(q)
    Q0, s0 = ur.inverse(p, T, q1_free=0.3, qw_free=0.4)
    Q1, sing1 = compiled(robot, T, 0.3, 0.4)
    assert np.array_equal(np.isnan(Q0), np.isnan(Q1))
    d = np.abs(wrap_angle(Q0 - Q1))
    assert np.nanmax(d[200:]) < 1e-10  # generic: rounding only
    assert np.nanmax(d[:200]) < 1e-6  # double roots: acos near +-1 amplifies rounding to ~sqrt(eps)
    assert np.nanmax(_poses_error(p, Q1[:200], T[:200])) < 1e-10  # and still exact poses
    assert np.array_equal(s0[200:], sing1[200:])


def test_special_values_and_near_singularities(arm):
    """Joint values at and within 1e-12 .. 1e-5 of the singular ones (0, +-pi/2, +-pi), mixed
    with random ones: never an empty answer, every branch exact (found by a hypothesis run:
    q5 = -1e-12 with a stretched elbow; folded elbows with a slack on the elbow cosine)."""
    _, robot, p = arm
    rng = np.random.default_rng(9)
    q = rng.uniform(-2 * np.pi, 2 * np.pi, (20000, 6))
    special = np.array([0, np.pi / 2, -np.pi / 2, np.pi, -np.pi, 1e-12, -1e-12, 1e-9, -1e-9, 1e-7, -1e-7, 1e-5])
    m = rng.random(q.shape) < 0.4
    q[m] = rng.choice(special, m.sum())
    q[0] = (3.0, 0.0, 0.0, 3.25, -1e-12, 0.0)
    T = robot.fk(q)
    Q, _ = compiled(robot, T)
    err = _poses_error(p, Q, T)
    assert (~np.isnan(err)).any(axis=1).all()
    assert np.nanmax(err) < 1e-10


def test_single_pose_kernel_equals_the_family_inverse_path(arm):
    """``robot.ik`` on a UR arm runs tool removal, the kernel and the windings in one compiled
    call (``ur_kernel.single``); the same result must come from the numpy path: the tool removed
    in numpy, ``ur.inverse`` (through the family, in slot order), then ``kernels.post_single``.
    With a tool frame, with and without a seed, on generic and wrist-singular poses (where A6
    is the seed's)."""
    from kr16kin.ik.closed_form import kernels

    _, robot, _ = arm
    tool = np.eye(4)
    tool[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    tool[:3, 3] = (0.02, -0.01, 0.15)
    tooled = robot.with_tool(tool)
    s = solver_for(tooled, "analytic")
    c = s._c.copy()
    c[kernels.COMMON.at.order] = np.arange(8)  # the family's inverse already returns slot order
    rng = np.random.default_rng(31)
    q = rng.uniform(robot.lower, robot.upper, (60, 6))
    q[:20, 4] = 0.0
    n_kept = 0
    H = kernels.SINGLE_HEAD
    for k, (qk, T) in enumerate(zip(q, tooled.fk(q))):
        seed = None if k % 2 else rng.uniform(-3, 3, 6)
        for limits in (True, False):
            r = s.solve(T, q_seed=seed, limits=limits)
            Q, sing = s.family.inverse((T @ np.linalg.inv(tool))[None], seed)
            R = np.ascontiguousarray(Q[0])
            r0 = kernels.SINGLE_ROW0
            F = np.empty((r0 + 2 * 8 * int(np.prod(c[kernels.COMMON.at.maxrep])) + 1, 6))  # room for every winding
            K = kernels.post_single(c, T, R, ~np.isnan(R[:, 0]), np.ascontiguousarray(sing[0]), limits, 0, 0.0, 0.0, F)
            F = F[r0:r0 + 2 * K + 1]  # the solutions its first K rows
            f = F.ravel()  # then the head, pos, ori, slot, code (K each) and the flags packed after the labels
            h = 6 * K + H
            b = f[h + 4 * K:].view(np.bool_)[:2 * K]
            assert F.shape == (2 * K + 1, 6) and len(r) == K > 0
            np.testing.assert_allclose(r.solutions, F[:K], rtol=0, atol=1e-9)
            assert np.array_equal(r.within_limits, b[:K]) and np.array_equal(r.singular, b[K:])
            # labels: equal, except that rounding may flip the sign of A5 = 0 at a wrist singularity
            codes = np.array([64 * x.status + x.turn for x in r.branches])
            assert np.array_equal(codes[~r.singular], f[h + 3 * K:h + 4 * K].view(np.int64)[~r.singular])
            assert list(r.info["branch_slots"]) == f[h + 2 * K:h + 3 * K].view(np.int64).tolist()
            assert r.success and r.position_residuals.max() < 1e-10
            if limits and k >= 20:  # generic: the generating configuration is among the solutions
                assert np.abs(r.solutions - qk).max(1).min() < 1e-6
            if seed is not None and k < 20:
                n_kept += int(np.isclose(r.solutions[:, 5], seed[5], atol=1e-9).any())
    assert n_kept >= 5  # the seed's A6 is used at the wrist singularity


def test_batch_residuals_are_pinocchio_residuals(arm):
    """``ik_batch`` on an exact UR arm measures each slot by the UR model's FK in the kernel (check
    8 proved it equal to the robot's): the residuals it reports are those of Pinocchio FK of the
    returned q, with a tool frame, at wrist-singular, shoulder-singular and near-stretched
    configurations and off the generating configurations; every pose keeps its generating one."""
    _, robot, _ = arm
    tool = np.eye(4)
    tool[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    tool[:3, 3] = (0.02, -0.01, 0.25)
    tooled = robot.with_tool(tool)
    rng = np.random.default_rng(12)
    q = rng.uniform(robot.lower, robot.upper, (800, 6))
    q[:100, 4] = rng.choice([0.0, np.pi], 100)  # wrist singular
    q[100:200, 2] = rng.choice([0.0, np.pi], 100) + rng.normal(0, 1e-6, 100)  # elbow near stretched / folded
    T = tooled.fk_batch(q)
    T[200:300, :3, 3] += rng.normal(0, 1e-3, (100, 3))  # off the generating configurations
    b = tooled.ik_batch(T)
    found = b.valid.any(axis=1)
    assert not tooled.family.refined and found[:200].all() and found[300:].all()
    assert found[200:300].mean() > 0.9  # moved 1 mm off: a few near-folded poses leave the workspace
    F = tooled.fk_batch(b.solutions[b.valid])
    Tv = np.repeat(T[:, None], 8, 1)[b.valid]
    pos = np.linalg.norm(F[:, :3, 3] - Tv[:, :3, 3], axis=1)
    M = np.swapaxes(F[:, :3, :3], 1, 2) @ Tv[:, :3, :3]
    v = np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0], M[:, 1, 0] - M[:, 0, 1]], 1)
    ang = np.arctan2(0.5 * np.linalg.norm(v, axis=1), 0.5 * (np.trace(M, axis1=1, axis2=2) - 1.0))
    np.testing.assert_allclose(b.position_residuals[b.valid], pos, rtol=0, atol=3e-15)
    np.testing.assert_allclose(b.orientation_residuals[b.valid], ang, rtol=0, atol=3e-15)
    assert (b.position_residuals[b.valid] <= TOL.position).all()
    d = np.abs(wrap_angle(b.solutions[100:200] - q[100:200, None])).max(-1)  # (wrist singular: A2-A4, A6 free)
    assert (np.nanmin(d, axis=1) < 1e-5).all()  # a double root within 1e-6: rounding amplified to ~1e-6
    d = np.abs(wrap_angle(b.solutions[300:] - q[300:, None])).max(-1)
    assert (np.nanmin(d, axis=1) < 1e-9).all()


def test_batch_residual_of_a_slot_clipped_onto_a_limit_is_measured_afresh(tmp_path):
    """A UR5 with A2 limited to [-3, 1] and A4 to [-1, 3] rad (ranges under one turn): a branch
    that leaves such a limit by less than ``TOL.limit`` is clipped onto it, and its reported
    residual must be Pinocchio FK's of the clipped configuration (about 1e-11 m), not the
    derived one's (rounding)."""
    text = erd_file("ur5_robot.urdf").read_text()
    for joint, lim in (("shoulder_lift_joint", 'lower="-3.0" upper="1.0"'), ("wrist_1_joint", 'lower="-1.0" upper="3.0"')):
        head, rest = text.split(f'<joint name="{joint}" type="revolute">', 1)
        old = 'lower="-6.28318530718" upper="6.28318530718"'
        assert old in rest.split("</joint>", 1)[0]
        text = head + f'<joint name="{joint}" type="revolute">' + rest.replace(old, lim, 1)
    path = tmp_path / "ur5_narrow.urdf"
    path.write_text(text)
    robot = Robot.from_urdf(path)
    assert robot.upper[1] == 1.0 and robot.lower[3] == -1.0
    rng = np.random.default_rng(13)
    q = rng.uniform(robot.lower, robot.upper, (40, 6))
    over = 0.5 * TOL.limit
    q[:20, 1] = robot.upper[1] + over
    q[20:, 3] = robot.lower[3] - over
    T = robot.fk_batch(q)
    b = robot.ik_batch(T)
    ok = b.valid & b.within_limits
    F = robot.fk_batch(b.solutions[ok])
    pos = np.linalg.norm(F[:, :3, 3] - np.repeat(T[:, None], 8, 1)[ok][:, :3, 3], axis=1)
    np.testing.assert_allclose(b.position_residuals[ok], pos, rtol=0, atol=3e-15)
    hit = np.abs(wrap_angle(b.solutions - q[:, None])).max(axis=2) < 1e-9  # the generating configuration
    assert hit.sum(axis=1).min() >= 1
    rows, at_limit = np.nonzero(hit)[0], b.solutions[hit]
    assert (at_limit[rows < 20, 1] == robot.upper[1]).all() and (at_limit[rows >= 20, 3] == robot.lower[3]).all()
    assert (b.position_residuals[hit] > 1e-13).all() and (b.position_residuals[hit] <= TOL.position).all()
