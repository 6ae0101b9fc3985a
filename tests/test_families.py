"""Family detection: OPW parameters derived from the model, checked against published values
and against the robot's own forward kinematics; refusals name the failed check."""

from __future__ import annotations

import numpy as np
import pytest
from arms import OPW_ARMS, load_arm, opw_urdf
from conftest import random_q

from kr16kin import Robot
from kr16kin.errors import KinematicsError
from kr16kin.ik.closed_form import opw
from kr16kin.ik.closed_form.detect import detect, zero_geometry
from kr16kin.tolerances import TOL

D = np.pi / 180


def test_kr16_parameters_are_the_reference_values(kr16):
    # kr16_2.md: a1 0.26, a2 0.035, b 0, c1 0.675, c2 0.68, c3 0.67, c4 0.158,
    # offsets [0, -90 deg, 0, 0, 0, 0], sign corrections [-1, 1, 1, -1, 1, -1]
    fam = detect(kr16)
    p = fam.params
    assert fam.kind == "opw"
    got = [p.a1, p.a2, p.b, p.c1, p.c2, p.c3, p.c4]
    np.testing.assert_allclose(got, [0.26, 0.035, 0.0, 0.675, 0.68, 0.67, 0.158], atol=1e-12)
    np.testing.assert_allclose(p.offsets, [0, -90 * D, 0, 0, 0, 0], atol=1e-12)
    assert p.sign_corrections == (-1, 1, 1, -1, 1, -1)
    np.testing.assert_allclose(fam.T_base_family, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(fam.T_family_tip, np.eye(4), atol=1e-12)
    np.testing.assert_array_equal(fam.order, np.arange(8))


def test_forward_agrees_with_pinocchio(kr16):
    fam = detect(kr16)
    Q = random_q(kr16, 500, seed=3)
    T = fam.T_base_family @ opw.forward(fam.params, Q) @ fam.T_family_tip
    np.testing.assert_allclose(T, kr16.fk_batch(Q), atol=1e-13)


@pytest.mark.parametrize("name", sorted(OPW_ARMS))
def test_published_parameter_sets_are_recovered(name, tmp_path):
    # URDFs generated from opw_kinematics' published sets: the derived parameters must
    # give the same forward kinematics and the same lengths (offsets/signs may be normalised).
    robot = load_arm(name, tmp_path)
    params, B, E = opw.derive(zero_geometry(robot), TOL.geometry)
    ref = OPW_ARMS[name]
    got = [params.a1, params.a2, params.b, params.c1, params.c2, params.c3, params.c4]
    np.testing.assert_allclose(got, [ref[k] for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4")], atol=1e-12)
    Q = random_q(robot, 200, seed=4)
    np.testing.assert_allclose(B @ opw.forward(params, Q) @ E, robot.fk_batch(Q), atol=1e-12)


def test_mounted_base_is_mapped(tmp_path):
    # A1 tilted and displaced relative to the chosen base frame: still OPW, through T_base_family.
    path = tmp_path / "mounted.urdf"
    path.write_text(opw_urdf("kr6_r700", mount=((0.3, -0.2, 1.1), (2.5, 0.4, -0.7))))
    robot = Robot.from_urdf(path, base="world", tip="tool0")
    fam = detect(robot)
    assert not np.allclose(fam.T_base_family, np.eye(4))
    np.testing.assert_allclose(fam.params.c2, OPW_ARMS["kr6_r700"]["c2"], atol=1e-12)
    Q = random_q(robot, 200, seed=5)
    np.testing.assert_allclose(fam.T_base_family @ opw.forward(fam.params, Q) @ fam.T_family_tip,
                               robot.fk_batch(Q), atol=1e-12)


def _edited_kr16(tmp_path, old: str, new: str) -> Robot:
    text = Robot.kr16().urdf_path.read_text()
    assert old in text
    path = tmp_path / "edited.urdf"
    path.write_text(text.replace(old, new))
    return Robot.from_urdf(path, base="base", tip="tool0")


@pytest.mark.parametrize("old, new, check", [
    ('<origin xyz="0 0 0" rpy="0 0 0"/>\n    <parent link="link_4"/>',
     '<origin xyz="0 0 0.03" rpy="0 0 0"/>\n    <parent link="link_4"/>', "A4 and A5 intersect"),
    ('<origin xyz="0.68 0 0" rpy="0 0 0"/>', '<origin xyz="0.68 0 0" rpy="0.1 0 0"/>', "A3 parallel to A2"),
    ('<origin xyz="0.26 0 0" rpy="0 0 0"/>', '<origin xyz="0.26 0 0" rpy="0 0 0.2"/>', None),
    ('<origin xyz="0 0 0" rpy="0 0 0"/>\n    <parent link="link_5"/>',
     '<origin xyz="0 0 0.02" rpy="0 0 0"/>\n    <parent link="link_5"/>', "A6 passes through"),
])
def test_non_opw_arm_is_refused_naming_the_check(tmp_path, old, new, check):
    robot = _edited_kr16(tmp_path, old, new)
    if check is None:  # A2 rotated about z: still OPW (A2 still perpendicular to A1), with b != 0
        fam = detect(robot)
        assert abs(fam.params.b) > 0.05
        Q = random_q(robot, 100, seed=6)
        np.testing.assert_allclose(fam.T_base_family @ opw.forward(fam.params, Q) @ fam.T_family_tip,
                                   robot.fk_batch(Q), atol=1e-12)
        return
    if check == "A3 parallel to A2":  # axes 4-6 still meet: OPW refuses, the spherical-wrist family takes it
        with pytest.raises(KinematicsError, match=check):
            opw.derive(zero_geometry(robot), TOL.geometry_loose)
        assert detect(robot).kind == "spherical"
        return
    with pytest.raises(KinematicsError) as exc:
        detect(robot)
    msg = str(exc.value)
    assert check in msg and "measured" in msg
    assert 'solver="numeric"' in msg and 'solver="bees"' in msg
    assert "UR:" in msg  # the other family's refusal is listed too
    with pytest.raises(KinematicsError):
        robot.ik(Robot.kr16().fk(np.zeros(6)), solver="analytic")
