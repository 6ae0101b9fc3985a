"""URDF swap: the same API on arms other than the KR 16-2.

Arms: the bundled KR 16-2, three OPW arms generated from published parameter sets
(ABB IRB 2400/10, KUKA KR 6 R700 sixx, Staubli TX40: :mod:`arms`) and example-robot-data's
UR3, UR5, UR10. Every check is against something independent of the closed forms: yourdfpy's
FK, the published OPW forward formula, Pinocchio-based ``robot.fk`` round trips, the generating
configuration, a count of windings done by integer arithmetic, the numeric solver.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yourdfpy
from arms import ARMS, FAMILY, OPW_ARMS, UR_DH, chain_urdf, erd_file, load_arm, opw_forward, opw_urdf
from hp_arms import hp_urdf, random_hp

from kr16kin import Robot
from kr16kin.errors import KinematicsError, URDFError
from kr16kin.ik.result import wrap_angle
from kr16kin.ik.closed_form.detect import detect

TWO_PI = 2 * np.pi


@pytest.fixture(scope="module")
def arm_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("arms")


@pytest.fixture(scope="module")
def robots(arm_dir) -> dict[str, Robot]:
    return {name: load_arm(name, arm_dir) for name in ARMS}


def _pose_error(robot: Robot, Q: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Max entry error of ``robot.fk(Q[i])`` against ``T[i]``, ``(N,)``."""
    return np.abs(robot.fk(Q) - T).max(axis=(-2, -1))


@pytest.mark.parametrize("name", ARMS)
def test_detected_family(robots, name):
    robot = robots[name]
    fam = detect(robot)
    assert fam.kind == FAMILY[name]
    if fam.kind == "opw" and name in OPW_ARMS:  # lengths are the published set
        ref = OPW_ARMS[name]
        got = [getattr(fam.params, k) for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4")]
        np.testing.assert_allclose(got, [ref[k] for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4")], atol=1e-12)
    if fam.kind == "ur":  # the published UR DH table
        d1, a2, a3, d4, d5, d6 = UR_DH[name]
        got = [fam.params.d1, fam.params.a2, fam.params.a3, fam.params.d4, fam.params.d5, fam.params.d6]
        np.testing.assert_allclose(got, [d1, -a2, -a3, d4, d5, d6], atol=1e-12)


@pytest.mark.parametrize("name", ARMS)
def test_fk_agrees_with_yourdfpy(robots, name):
    robot = robots[name]
    urdf = yourdfpy.URDF.load(str(robot.urdf_path), build_scene_graph=True, load_meshes=False)
    Q = np.random.default_rng(10).uniform(robot.lower, robot.upper, (200, 6))
    ours = robot.fk(Q)
    for q, T in zip(Q, ours):
        urdf.update_cfg(dict(zip(robot.joint_names, q)))
        theirs = urdf.get_transform(robot.tip_link, robot.base_link)
        assert np.abs(theirs - T).max() < 1e-12
    if name in OPW_ARMS:  # and the generated file is the published OPW chain
        assert np.abs(opw_forward(name, Q) - ours).max() < 1e-12


@pytest.mark.parametrize("name", ARMS)
def test_analytic_round_trip_1000(robots, name):
    """10^3 random in-limit q: every in-limit branch reproduces the pose to 1e-10 and one of
    them is q (mod 2 pi: the batch keeps one in-limit winding per branch)."""
    robot = robots[name]
    q = np.random.default_rng(11).uniform(robot.lower, robot.upper, (1000, 6))
    T = robot.fk(q)
    res = robot.ik_batch(T)
    assert res.solutions.shape == (1000, 8, 6)
    ok = res.within_limits
    assert ok.any(axis=1).all()
    S = res.solutions[ok]
    assert robot.within_limits(S).all()
    pose_err = _pose_error(robot, S, np.broadcast_to(T[:, None], (1000, 8, 4, 4))[ok])
    assert pose_err.max() < 1e-10
    dq = np.where(ok, np.abs(wrap_angle(res.solutions - q[:, None])).max(-1), np.inf)
    assert dq.min(axis=1).max() < 1e-10


@pytest.mark.parametrize("name", ARMS)
def test_single_pose_ik_gives_every_winding(robots, name):
    """``robot.ik``: every in-limit solution, each winding of a joint whose range exceeds one
    turn; the generating q itself (not mod 2 pi) is among them, and the count is the product
    over joints of the in-limit windings of each geometric branch (integer arithmetic here)."""
    robot = robots[name]
    lo, hi = robot.lower, robot.upper
    q = np.random.default_rng(12).uniform(lo, hi, (15, 6))
    for qk in q:
        T = robot.fk(qk)
        res = robot.ik(T)
        S = np.asarray(res.solutions)
        assert res.success and robot.within_limits(S).all()
        assert _pose_error(robot, S, T).max() < 1e-10
        assert np.abs(S - qk).max(-1).min() < 1e-10
        raw = np.asarray(robot.ik(T, limits=False).solutions)
        windings = np.floor((hi + 1e-10 - raw) / TWO_PI) - np.ceil((lo - 1e-10 - raw) / TWO_PI) + 1
        assert len(S) == int(np.prod(np.maximum(windings, 0), axis=1).sum())
        i, j = np.triu_indices(len(S), 1)
        assert np.abs(S[i] - S[j]).max(-1).min() > 1e-6  # all distinct


def test_ur_windings_multiply_solutions(robots):
    """UR joints span +-2 pi (the elbow +-pi): a generic UR5 pose has 8 * 2^5 = 256 in-limit
    solutions (the documented bound), and ``limits=False`` gives the 8 geometric branches."""
    robot = robots["ur5"]
    T = robot.fk(np.array([0.3, -1.2, 1.1, -0.4, 0.9, 0.2]))
    assert len(robot.ik(T).solutions) == 256
    assert len(robot.ik(T, limits=False).solutions) == 8


@pytest.mark.parametrize("name", ["ur3", "ur10"])
def test_ur_in_limit_set_equals_ssik(robots, name):
    """Every winding of every branch, against ssik (an independent solver that also enumerates
    the in-limit windings): the same set of configurations, not only the same count."""
    import ssik

    robot = robots[name]
    m = ssik.Manipulator.from_urdf(str(robot.urdf_path), ee=robot.tip_link)
    q = np.random.default_rng(17).uniform(robot.lower, robot.upper, (10, 6))
    for qk in q:
        T = robot.fk(qk)
        ours = np.asarray(robot.ik(T).solutions)
        theirs = np.array([s.q for s in m.solve(T)])
        assert len(ours) == len(theirs)
        d = np.abs(ours[:, None] - theirs[None]).max(-1)
        assert d.min(1).max() < 1e-8 and d.min(0).max() < 1e-8


def test_continuous_joints_are_one_turn(arm_dir):
    """Continuous A4 and A6 (IRB 2400 edited): limits become [-pi, pi], one winding each."""
    text = opw_urdf("irb2400")
    for j in (4, 6):
        text, n = re.subn(rf'(<joint name="joint_{j}" type=")revolute(">(?:(?!</joint>).)*?)<limit lower="[^"]*" '
                          r'upper="[^"]*" ', r"\1continuous\2<limit ", text, flags=re.S)
        assert n == 1
    path = arm_dir / "irb2400_continuous.urdf"
    path.write_text(text)
    robot = Robot.from_urdf(path)
    assert robot.continuous.tolist() == [False, False, False, True, False, True]
    np.testing.assert_allclose(robot.lower[[3, 5]], -np.pi)
    np.testing.assert_allclose(robot.upper[[3, 5]], np.pi)
    q = np.random.default_rng(13).uniform(robot.lower, robot.upper, (20, 6))
    for qk in q:
        T = robot.fk(qk)
        S = np.asarray(robot.ik(T).solutions)
        assert len(S) <= 8 and np.abs(S[:, [3, 5]]).max() <= np.pi
        assert np.abs(S - qk).max(-1).min() < 1e-10


def test_tool_and_other_base_on_a_ur():
    """A TCP offset by ``tool=`` and the chain from ``base_link``: the solver removes the tool."""
    from scipy.spatial.transform import Rotation

    tool = np.eye(4)
    tool[:3, :3] = Rotation.from_rotvec([0.2, -0.5, 0.1]).as_matrix()
    tool[:3, 3] = (0.03, -0.01, 0.15)
    robot = Robot.from_urdf(erd_file("ur10_robot.urdf"), base="base_link", tool=tool)
    assert robot.base_link == "base_link" and detect(robot).kind == "ur"
    q = np.random.default_rng(15).uniform(robot.lower, robot.upper, (200, 6))
    T = robot.fk(q)
    np.testing.assert_allclose(T, Robot.from_urdf(erd_file("ur10_robot.urdf"), base="base_link").fk(q) @ tool,
                               atol=1e-14)
    res = robot.ik_batch(T)
    ok = res.within_limits
    assert _pose_error(robot, res.solutions[ok], np.broadcast_to(T[:, None], (200, 8, 4, 4))[ok]).max() < 1e-10
    dq = np.where(ok, np.abs(wrap_angle(res.solutions - q[:, None])).max(-1), np.inf)
    assert dq.min(axis=1).max() < 1e-10


# ----------------------------------------------------------------------------- refusals


@pytest.mark.parametrize("n", [5, 7])
def test_wrong_chain_length_is_refused(tmp_path, n):
    path = tmp_path / f"chain{n}.urdf"
    path.write_text(chain_urdf(n))
    with pytest.raises(URDFError, match=rf"6 movable joints .*per leaf: tool0: {n}\)"):
        Robot.from_urdf(path)
    with pytest.raises(URDFError, match=rf"expected 6 revolute joints between 'base_link' and 'tool0', found {n}: "
                                        r"joint_1 \(revolute\)"):
        Robot.from_urdf(path, tip="tool0")


def test_gripper_and_extra_branches_are_fine(tmp_path):
    """Extra movable joints off the chain (two gripper fingers) are locked; the chain is the 6R arm."""
    text = opw_urdf("kr6_r700")
    extra = "".join(
        f'  <link name="finger_{k}"/>\n  <joint name="finger_{k}_joint" type="prismatic">\n'
        f'    <parent link="tool0"/>\n    <child link="finger_{k}"/>\n    <origin xyz="0 {s}0.02 0.05" rpy="0 0 0"/>\n'
        f'    <axis xyz="0 1 0"/>\n    <limit lower="0" upper="0.04" effort="10" velocity="1"/>\n  </joint>\n'
        for k, s in ((1, ""), (2, "-")))
    path = tmp_path / "kr6_gripper.urdf"
    path.write_text(text.replace("</robot>", extra + "</robot>"))
    robot = Robot.from_urdf(path, tip="tool0")
    assert robot.dof == 6 and detect(robot).kind == "opw"
    q = np.random.default_rng(14).uniform(robot.lower, robot.upper, (50, 6))
    np.testing.assert_allclose(robot.fk(q), opw_forward("kr6_r700", q), atol=1e-12)


def test_arm_of_neither_family_is_refused_but_numeric_works(tmp_path):
    path = tmp_path / "general6.urdf"  # a random 6R arm (chain_urdf(6) has a spherical base: a family now)
    path.write_text(hp_urdf(*random_hp("general", np.random.default_rng(0))))
    robot = Robot.from_urdf(path)
    q = np.full(6, 0.3)
    T = robot.fk(q)
    with pytest.raises(KinematicsError) as exc:
        robot.ik(T, solver="analytic")
    msg = str(exc.value)
    assert "OPW: OPW check failed" in msg and "UR: not a UR-type arm: axes 2, 3, 4 are not parallel" in msg
    assert "SPHERICAL: not a spherical-wrist arm: axes 4, 5, 6 do not meet" in msg
    assert 'solver="numeric"' in msg and 'solver="bees"' in msg
    res = robot.ik(T, solver="numeric")
    assert res.success and _pose_error(robot, np.asarray(res.solutions), T).max() < 1e-9


# ----------------------------------------------------------------------------- CLI


def test_cli_info_prints_the_family(capsys, arm_dir):
    from kr16kin.cli import main

    assert main(["info", "--urdf", str(erd_file("ur5_robot.urdf"))]) == 0
    out = capsys.readouterr().out
    assert "IK family  ur" in out
    assert re.search(r"d4\s+0\.10915\s+\[m\]", out) and re.search(r"a2\s+0\.425\s+\[m\]", out)
    path = arm_dir / "tx40_cli.urdf"
    path.write_text(opw_urdf("tx40"))
    assert main(["info", "--urdf", str(path)]) == 0
    out = capsys.readouterr().out
    assert "IK family  opw" in out and re.search(r"\bb\s+0\.035\s+\[m\]", out)
    path = arm_dir / "general6_cli.urdf"  # a random 6R arm: no closed-form family (chain_urdf(6) has a spherical base)
    path.write_text(hp_urdf(*random_hp("general", np.random.default_rng(0))))
    assert main(["info", "--urdf", str(path), "--json"]) == 0
    import json

    fam = json.loads(capsys.readouterr().out)["ik_family"]
    assert fam["kind"] is None and "no closed-form IK family" in fam["reason"]



# ----------------------------------------------------------------------------- Bees Algorithm


@pytest.mark.slow
@pytest.mark.parametrize("name", ARMS)
def test_bees_finds_a_solution_for_100_reachable_poses(robots, name):
    """``solver="bees"`` with ``polish=True`` (BA to a coarse fitness, Levenberg-Marquardt
    finishing: pure BA takes ~0.5-1 s a pose) finds a valid solution for every one of 100
    reachable poses (FK of random in-limit q), one call each.

    Budget: 50 000 fitness evaluations (deterministic; the wall-time limit is set out of the
    way so that the outcome does not depend on the machine's load). Poses whose first BA run
    sticks in a local minimum on a joint limit (KR 6 R700 pose 21, TX40 pose 80) are solved by
    the solver's own restarts (``info["runs"]`` > 1), not by the test.
    """
    robot = robots[name]
    q = np.random.default_rng(16).uniform(robot.lower, robot.upper, (100, 6))
    T = robot.fk(q)
    missed = []
    for k, Tk in enumerate(T):
        res = robot.ik(Tk, solver="bees", polish=True, seed=k, max_evaluations=50_000, time_limit=120.0)
        if not res.success:
            assert res.message and len(res.solutions) == 1  # the best configuration, with the reason
            missed.append((k, res.message))
            continue
        S = np.asarray(res.solutions)
        assert robot.within_limits(S).all()
        assert np.abs(robot.fk(S[0]) - Tk).max() < 1e-9  # checked here, not by the solver's word
    assert not missed, f"{name}: BA missed {len(missed)} of 100 reachable poses: {missed}"


def _distinct(Q: np.ndarray, wrap: bool, tol: float = 1e-7) -> np.ndarray:
    """The rows of ``Q`` kept by a greedy duplicate removal (max joint difference, mod 2 pi with
    ``wrap``, under ``tol``)."""
    d = Q[:, None] - Q[None]
    close = np.abs(np.angle(np.exp(1j * d)) if wrap else d).max(-1) < tol  # every pair's distance at once
    keep = np.zeros(len(Q), bool)
    for i in range(len(Q)):  # row i kept unless a kept earlier row is within tol
        keep[i] = not (close[i, :i] & keep[:i]).any()
    return Q[keep].reshape(-1, Q.shape[1])


def _singular_configurations(name: str, robot: Robot, rng: np.random.Generator) -> np.ndarray:
    """Configurations at and near (1e-9 .. 1e-6 rad) the arm's singularities: wrist, elbow
    stretched/folded and, on the TX40 (b != 0), the shoulder (wrist centre at the distance b
    from A1, where the two shoulder branches meet)."""
    from kr16kin.ik import elbow_angle

    fam = detect(robot)
    Q = []
    for delta in (0.0, 1e-9, 1e-8, 1e-7, 1e-6):
        for _ in range(6):
            q = rng.uniform(0.8 * robot.lower, 0.8 * robot.upper)
            if fam.kind == "opw":
                phi = elbow_angle(robot)
                qs = [q.copy() for _ in range(4)]
                qs[0][4] = delta  # wrist
                qs[1][2] = phi + delta  # stretched
                qs[2][2] = phi + np.pi + delta  # folded
                if name == "tx40":  # a2 = 0, c2 = c3: the wrist centre is at distance b from A1 when q3 = -2 q2
                    qs[3][1] = rng.uniform(-1.0, 1.0)
                    qs[3][2] = -2 * qs[3][1] + delta
            else:
                qs = [q.copy() for _ in range(4)]
                qs[0][4], qs[1][4] = delta, np.pi + delta  # wrist
                qs[2][2], qs[3][2] = delta, np.pi - delta  # elbow stretched / folded
            Q += [x for x in qs if np.all((x >= robot.lower) & (x <= robot.upper))]
    return np.array(Q)


@pytest.mark.parametrize("name", ["kr16", "tx40", "ur5"])
def test_coincident_branches_are_returned_once_and_nothing_else_is_dropped(robots, name):
    """At and near singularities two geometric branches can coincide: ``robot.ik`` must return
    each solution once, and must not drop a distinct one. Reference: the raw branches of
    ``ik_batch`` with a greedy duplicate removal in numpy, then (with limits) every in-limit
    winding of each, by brute force."""
    robot = robots[name]
    rng = np.random.default_rng(41)
    Q = _singular_configurations(name, robot, rng)
    assert len(Q) >= 60
    T = robot.fk(Q)
    raw = robot.ik_batch(T, limits=False)
    ks = np.array(np.meshgrid(*[np.arange(-2, 3)] * 6, indexing="ij")).reshape(6, -1).T
    n_coincident = 0
    for k in range(len(Q)):
        distinct = _distinct(raw.solutions[k][raw.valid[k]], wrap=True)
        n_coincident += int(raw.valid[k].sum() > len(distinct))
        r = robot.ik(T[k], limits=False)
        d = np.abs(np.angle(np.exp(1j * (r.solutions[:, None] - distinct[None])))).max(-1)
        assert len(r) == len(distinct) and (d.min(0) < 1e-7).all(), (name, Q[k])
        C = (distinct[:, None] + 2 * np.pi * ks[None]).reshape(-1, 6)
        C = _distinct(C[np.all((C >= robot.lower - 1e-10) & (C <= robot.upper + 1e-10), axis=1)], wrap=False)
        r = robot.ik(T[k])
        d = np.abs(r.solutions[:, None] - C[None]).max(-1)
        assert len(r) == len(C) and (d.min(0) < 1e-7).all() and (d.min(1) < 1e-7).all(), (name, Q[k])
        own = np.abs(r.solutions[:, None] - r.solutions[None]).max(-1) + np.eye(len(r))
        assert len(r) < 2 or own.min() >= 1e-7  # no duplicates
    assert n_coincident >= 10  # the cases this test is about did occur


def test_elbow_angle_is_where_the_arm_is_stretched(robots):
    """At A3 = elbow_angle the wrist point (origin of joint 5), seen along A3, is on the line
    from joint 2 through joint 3, beyond joint 3; at elbow_angle + pi it is on that line folded
    back. Checked with Pinocchio's joint placements at random values of the other joints."""
    import pinocchio as pin

    from kr16kin.ik import elbow_angle

    rng = np.random.default_rng(43)
    for arm, robot in robots.items():
        phi = elbow_angle(robot)
        m, d = robot.model, robot.model.createData()
        for q in rng.uniform(robot.lower, robot.upper, (20, 6)):
            for extra, sign in ((0.0, 1.0), (np.pi, -1.0)):
                q[2] = phi + extra
                pin.forwardKinematics(m, d, q)
                o2, o3, o5 = (d.oMi[i].translation for i in (2, 3, 5))
                a3 = d.oMi[3].rotation @ robot.joint_axes[2]
                u, v = o3 - o2, o5 - o3
                u, v = u - a3 * (a3 @ u), v - a3 * (a3 @ v)
                assert np.linalg.norm(np.cross(u, v)) < 1e-12 * np.linalg.norm(u) * np.linalg.norm(v), arm
                assert sign * (u @ v) > 0, arm
