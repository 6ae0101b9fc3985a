"""Robot: FK against independent implementations, batched FK, Jacobian, limits, bad input."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from conftest import random_q
from scipy.spatial.transform import Rotation

from kr16kin import InputError, Robot, URDFError
from kr16kin.poses import orientation_distance

DEG = np.pi / 180


def rot(axis, angle):
    return Rotation.from_rotvec(np.asarray(axis, float) * angle).as_matrix()


def tf(xyz=(0, 0, 0), R=np.eye(3)):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = xyz
    return T


# The reference table (shared/reference/kr16_2.md), typed in by hand: origin xyz and axis per joint.
REFERENCE_TABLE = [
    ((0, 0, 0.675), (0, 0, -1)),
    ((0.26, 0, 0), (0, 1, 0)),
    ((0.68, 0, 0), (0, 1, 0)),
    ((0.67, 0, -0.035), (-1, 0, 0)),
    ((0, 0, 0), (0, 1, 0)),
    ((0, 0, 0), (-1, 0, 0)),
]
TOOL0 = tf((0.158, 0, 0), rot((0, 1, 0), np.pi / 2))


def fk_by_hand(q):
    T = np.eye(4)
    for (xyz, axis), qi in zip(REFERENCE_TABLE, q):
        T = T @ tf(xyz) @ tf(R=rot(axis, qi))
    return T @ TOOL0


def test_zero_pose_flange(kr16):
    T = kr16.fk(np.zeros(6))
    np.testing.assert_allclose(T[:3, 3], [1.768, 0.0, 0.640], atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)  # flange z along base +x


def test_reference_table(kr16):
    assert kr16.joint_names == [f"joint_a{i}" for i in range(1, 7)]
    lower = np.array([-185, -155, -130, -350, -130, -350]) * DEG
    upper = np.array([185, 35, 154, 350, 130, 350]) * DEG
    speed = np.array([156, 156, 156, 330, 330, 615]) * DEG
    np.testing.assert_allclose(kr16.lower, lower, atol=1e-12)
    np.testing.assert_allclose(kr16.upper, upper, atol=1e-12)
    np.testing.assert_allclose(kr16.velocity_limits, speed, atol=1e-12)
    assert np.all(kr16.effort_limits > 0)
    assert (kr16.base_link, kr16.tip_link, kr16.dof) == ("base", "tool0", 6)


def test_fk_matches_hand_product(kr16):
    for q in random_q(kr16, 200, seed=1):
        np.testing.assert_allclose(kr16.fk(q), fk_by_hand(q), atol=1e-12)


def test_fk_matches_yourdfpy(kr16):
    urdf = yourdfpy.URDF.load(str(kr16.urdf_path), build_scene_graph=True, load_meshes=False)
    Q = random_q(kr16, 1000, seed=2)
    ours = kr16.fk(Q)
    for q, T in zip(Q, ours):
        urdf.update_cfg(dict(zip(kr16.joint_names, q)))
        theirs = urdf.get_transform("tool0", "base")
        assert np.abs(theirs[:3, 3] - T[:3, 3]).max() < 1e-12
        assert orientation_distance(theirs, T) < 1e-12


def test_batch_fk_matches_pinocchio(kr16):
    Q = random_q(kr16, 3000, seed=3)
    Q = np.concatenate([Q, random_q(kr16, 5000, seed=4)])
    batch = kr16.fk_batch(Q)
    idx = np.random.default_rng(0).choice(len(Q), 500, replace=False)
    for i in idx:
        pin.framesForwardKinematics(kr16.model, kr16.data, Q[i])
        ref = kr16.data.oMf[kr16.model.getFrameId("tool0")].homogeneous
        assert np.abs(batch[i][:3, 3] - ref[:3, 3]).max() < 1e-12
        assert orientation_distance(batch[i], ref) < 1e-12
    # a small batch (a BA swarm) on its own: same answers
    small = kr16.fk_batch(Q[idx[:100]])
    for T, i in zip(small, idx[:100]):
        pin.framesForwardKinematics(kr16.model, kr16.data, Q[i])
        ref = kr16.data.oMf[kr16.model.getFrameId("tool0")].homogeneous
        assert np.abs(T[:3, 3] - ref[:3, 3]).max() < 1e-12
        assert orientation_distance(T, ref) < 1e-12
    np.testing.assert_allclose(kr16.fk_position_batch(Q[:10]), batch[:10, :3, 3], atol=1e-14)


def _oblique_arm_urdf() -> str:
    """A made-up 6R chain with oblique axes, rotated joint origins and a fixed link above the
    base (nothing a KR 16-specific shortcut of the batch FK could get right by accident)."""
    rng = np.random.default_rng(11)
    joints = []
    parents = ["base"] + [f"l{i}" for i in range(1, 7)]
    for i in range(6):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        xyz, rpy = rng.uniform(-0.3, 0.3, 3), rng.uniform(-np.pi, np.pi, 3)
        joints.append(f"""
  <joint name="j{i + 1}" type="revolute"><parent link="{parents[i]}"/><child link="l{i + 1}"/>
    <origin xyz="{' '.join(f'{v:.17g}' for v in xyz)}" rpy="{' '.join(f'{v:.17g}' for v in rpy)}"/>
    <axis xyz="{' '.join(f'{v:.17g}' for v in axis)}"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>""")
    links = "".join(f'<link name="{n}"/>' for n in ["world", "base", *parents[1:], "tip"])
    return f"""<robot name="oblique">{links}
  <joint name="mount" type="fixed"><parent link="world"/><child link="base"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.2 1.1"/></joint>{''.join(joints)}
  <joint name="flange" type="fixed"><parent link="l6"/><child link="tip"/>
    <origin xyz="0.05 0.02 0.11" rpy="0.4 0.1 -0.7"/></joint>
</robot>"""


def test_batch_fk_generic_chain_matches_pinocchio():
    """fk_batch (the compiled kernel) on an oblique-axis chain with a tool, against Pinocchio
    one configuration at a time, for batch sizes 1, small (BA swarms) and large."""
    tool = tf((0.01, -0.02, 0.15), rot((1, 1, 0) / np.sqrt(2), 0.4))
    r = Robot(_oblique_arm_urdf(), base="base", tip="tip", tool=tool)
    Q = np.random.default_rng(12).uniform(-3, 3, size=(1200, 6))
    for n in (1, 7, 1200):
        batch = r.fk_batch(Q[:n])
        ref = r.fk_pinocchio(Q[:n])
        assert batch.shape == (n, 4, 4)
        assert np.abs(batch - ref).max() < 1e-12
    assert np.abs(r.fk_batch(Q[3]) - r.fk(Q[3])).max() < 1e-12
    # a non-contiguous view gives the same answers
    assert np.abs(r.fk_batch(Q[::-3]) - r.fk_pinocchio(Q[::-3])).max() < 1e-12


def test_fk_shapes(kr16):
    assert kr16.fk(np.zeros(6)).shape == (4, 4)
    assert kr16.fk(np.zeros((5, 6))).shape == (5, 4, 4)
    assert kr16.fk_batch(np.zeros(6)).shape == (4, 4)
    assert kr16.fk(np.zeros((0, 6))).shape == (0, 4, 4)


def test_tool_frame():
    tool = tf((0.01, -0.02, 0.15), rot((1, 1, 0) / np.sqrt(2), 0.4))
    bare, tooled = Robot.kr16(), Robot.kr16(tool=tool)
    Q = random_q(bare, 50, seed=5)
    np.testing.assert_allclose(tooled.fk(Q), bare.fk(Q) @ tool, atol=1e-12)
    np.testing.assert_allclose(tooled.fk(Q[0]), bare.fk(Q[0]) @ tool, atol=1e-12)
    np.testing.assert_allclose(bare.with_tool(tool).fk(Q[1]), tooled.fk(Q[1]), atol=0)


@pytest.mark.parametrize("frame", ["base", "tool"])
def test_jacobian_against_finite_differences(kr16, frame):
    eps = 1e-6
    for q in random_q(kr16, 5, seed=6):
        J = kr16.jacobian(q, frame=frame)
        T0 = kr16.fk(q)
        num = np.empty((6, 6))
        for j in range(6):
            dq = np.zeros(6)
            dq[j] = eps
            Tp, Tm = kr16.fk(q + dq), kr16.fk(q - dq)
            v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps)
            w = Rotation.from_matrix(Tp[:3, :3] @ Tm[:3, :3].T).as_rotvec() / (2 * eps)
            if frame == "tool":
                v, w = T0[:3, :3].T @ v, T0[:3, :3].T @ w
            num[:, j] = np.concatenate([v, w])
        np.testing.assert_allclose(J, num, atol=1e-7)


def test_within_limits(kr16):
    mid = 0.5 * (kr16.lower + kr16.upper)
    assert kr16.within_limits(mid) is True
    out = mid.copy()
    out[1] = kr16.upper[1] + 1e-6
    assert kr16.within_limits(out) is False
    np.testing.assert_array_equal(kr16.within_limits(np.stack([mid, out])), [True, False])


@pytest.mark.parametrize("bad, match", [
    (np.zeros(5), r"shape \(6,\) or \(N, 6\), got \(5,\)"),
    (np.zeros((2, 7)), r"got \(2, 7\)"),
    (np.array([0, 0, np.nan, 0, 0, 0]), r"q\[2\] = nan"),
    (np.array([[0, 0, 0, 0, 0, 0], [0, np.inf, 0, 0, 0, 0]]), r"q\[1, 1\] = inf"),
])
def test_bad_q(kr16, bad, match):
    with pytest.raises(ValueError, match=match):
        kr16.fk(bad)
    with pytest.raises(InputError):
        kr16.fk_batch(np.atleast_2d(bad))


def test_bad_jacobian_frame(kr16):
    with pytest.raises(ValueError, match="'world'"):
        kr16.jacobian(np.zeros(6), frame="world")


def _write(tmp_path, text, name="r.urdf"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_urdf_missing_file(tmp_path):
    with pytest.raises(URDFError, match=r"nope\.urdf: cannot read"):
        Robot.from_urdf(tmp_path / "nope.urdf")


def test_urdf_not_xml(tmp_path):
    p = _write(tmp_path, "<robot name='x'><link name='a'></robot")
    with pytest.raises(URDFError, match="not valid XML") as e:
        Robot.from_urdf(p)
    assert str(p) in str(e.value)


def test_urdf_missing_link(kr16):
    with pytest.raises(URDFError, match="tip link 'gripper' is not in the URDF"):
        Robot.from_urdf(kr16.urdf_path, tip="gripper")


def test_urdf_wrong_joint_count(kr16, tmp_path):
    with pytest.raises(URDFError, match="expected 6 revolute joints between 'base' and 'link_4', found 4"):
        Robot.from_urdf(kr16.urdf_path, base="base", tip="link_4")
    # A 7th revolute joint after the flange.
    text = kr16.urdf_path.read_text().replace("</robot>", """
  <link name="extra"/>
  <joint name="joint_a7" type="revolute"><parent link="tool0"/><child link="extra"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>""")
    p = _write(tmp_path, text)
    with pytest.raises(URDFError, match="found 7") as e:
        Robot.from_urdf(p, tip="extra")
    assert str(p) in str(e.value)


def test_chain_found_automatically(kr16):
    auto = Robot.from_urdf(kr16.urdf_path)
    assert (auto.base_link, auto.tip_link) == ("base_link", "tool0")
    q = random_q(kr16, 1, seed=7)[0]
    np.testing.assert_allclose(auto.fk(q), kr16.fk(q), atol=1e-15)


def test_extra_branch_is_locked(kr16, tmp_path):
    """A gripper finger off the chain (a 7th joint elsewhere in the tree) is locked, not counted."""
    text = kr16.urdf_path.read_text().replace("</robot>", """
  <link name="finger"/>
  <joint name="finger_joint" type="revolute"><parent link="link_6"/><child link="finger"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>""")
    r = Robot.from_urdf(_write(tmp_path, text), tip="tool0")
    assert r.joint_names == kr16.joint_names
    q = random_q(kr16, 1, seed=8)[0]
    np.testing.assert_allclose(r.fk(q), kr16.fk(q), atol=1e-15)
    np.testing.assert_allclose(r.fk_batch(q[None]), kr16.fk(q)[None], atol=1e-14)


def test_continuous_joint_gets_one_turn(kr16, tmp_path):
    text = kr16.urdf_path.read_text().replace(
        '<joint name="joint_a6" type="revolute">', '<joint name="joint_a6" type="continuous">')
    r = Robot.from_urdf(_write(tmp_path, text))
    assert r.continuous.tolist() == [False] * 5 + [True]
    assert r.dof == 6
    np.testing.assert_allclose([r.lower[5], r.upper[5]], [-np.pi, np.pi])
    q = random_q(kr16, 1, seed=9)[0]
    q[5] = 1.0
    np.testing.assert_allclose(r.fk(q), kr16.fk(q), atol=1e-15)


class _MyRobot(Robot):
    """A user's subclass: copies made below the facade must come back as this class."""


def _ik_round_trip(robot, q):
    """IK of fk_by_hand(q) on ``robot`` (its ``.ik``): every solution reproduces the hand-computed pose."""
    T = fk_by_hand(q) @ robot.tool
    res = robot.ik(T)
    assert res.success and len(res) >= 1
    assert np.abs(np.array([fk_by_hand(s) for s in res.solutions]) @ robot.tool - T).max() < 1e-9
    assert np.min(np.abs(res.solutions - q).max(axis=1)) < 1e-9  # the generating configuration is among them


def test_copies_keep_the_callers_class(tmp_path):
    import pickle

    from kr16kin.accuracy.calibration import calibrate
    from kr16kin.accuracy.errormodel import load_model
    from kr16kin.accuracy.kinparams import ParametricChain, perturbed_robot
    from kr16kin.accuracy.simulate import SimulatedArm
    from kr16kin.chain.model import Arm

    q = np.array([0.3, -1.2, 1.4, 0.5, 0.7, -0.4])
    tool = tf((0.0, 0.0, 0.1))
    mine = _MyRobot.kr16()
    copies = {
        "with_tool": mine.with_tool(tool),
        "pickle": pickle.loads(pickle.dumps(mine)),
        "perturbed_robot": perturbed_robot(ParametricChain(mine), None),
    }
    for how, r in copies.items():
        assert type(r) is _MyRobot, how
        _ik_round_trip(r, q)
    arm = SimulatedArm.create(mine, seed=0)
    cal = calibrate(arm.nominal, *(lambda c: (c.q, c.positions))(arm.campaign(120, seed=1)))
    assert type(arm.nominal) is _MyRobot and type(arm.truth) is _MyRobot and type(cal.robot) is _MyRobot
    # defaults below the facade (no arm given to copy) are the user's Robot, with .ik
    assert type(SimulatedArm.create(seed=0).nominal) is Robot
    assert type(load_model(cal.model.save(tmp_path / "m.json")).robot) is Robot
    # the model alone has no hand-offs; Robot adds them and nothing else
    plain = Arm.kr16()
    assert not hasattr(plain, "ik") and type(plain.with_tool(tool)) is Arm
    np.testing.assert_allclose(plain.fk(q), fk_by_hand(q), atol=1e-12)
