"""Robots from parameter tables (kr16kin.dh, Robot.from_dh, Robot.from_opw), checked against the
bundled KR 16-2 URDF, example-robot-data's UR5, each other (PUMA 560 standard vs modified), the
DH product computed here by hand, and yourdfpy reading the written file."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yourdfpy
from arms import OPW_ARMS, UR_DH, erd_file, opw_forward
from dh_arms import DH_ARMS, PUMA560_MODIFIED, PUMA560_STANDARD

from kr16kin import Robot
from kr16kin.dh import dh_forward
from kr16kin.errors import InputError

P2 = math.pi / 2
RX_PI = np.diag([1.0, -1.0, -1.0, 1.0])  # Rx(pi)
RZ_PI = np.diag([-1.0, -1.0, 1.0, 1.0])  # Rz(pi)

#: The KR 16-2 as written in the README: DH frame 0 = base_link turned by pi about x (z0 along
#: A1's axis, which points down), joint directions as the URDF's (so q is the same), tool0 =
#: DH frame 6 (standard), = DH frame 6 . Rx(pi) (modified: z6 must lie along A6).
KR16_STANDARD = dict(a=[0.26, 0.68, 0.035, 0, 0, 0], alpha=[P2, 0, -P2, P2, -P2, math.pi],
                     d=[-0.675, 0, 0, -0.67, 0, -0.158], theta=[0, 0, P2, 0, 0, 0])
KR16_MODIFIED = dict(a=[0, 0.26, 0.68, 0.035, 0, 0], alpha=[0, P2, 0, -P2, P2, -P2],
                     d=[-0.675, 0, 0, -0.67, 0, -0.158], theta=[0, 0, P2, 0, 0, 0])


def _table(t: dict) -> dict:
    return {k: t[k] for k in ("a", "alpha", "d", "theta")}


def _q(n: int = 50, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, 6))


def test_dh_product_by_hand() -> None:
    """fk equals T1(q1)...T6(q6) written out here (standard and modified), for random tables."""
    rng = np.random.default_rng(3)

    def rz(t): return np.array([[np.cos(t), -np.sin(t), 0, 0], [np.sin(t), np.cos(t), 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    def rx(t): return np.array([[1, 0, 0, 0], [0, np.cos(t), -np.sin(t), 0], [0, np.sin(t), np.cos(t), 0], [0, 0, 0, 1]])
    def tr(x, z): return np.array([[1, 0, 0, x], [0, 1, 0, 0], [0, 0, 1, z], [0, 0, 0, 1.0]])

    for convention in ("standard", "modified"):
        a, al, d, th = rng.uniform(-1, 1, 6), rng.uniform(-np.pi, np.pi, 6), rng.uniform(-1, 1, 6), rng.uniform(-3, 3, 6)
        robot = Robot.from_dh(a, al, d, th, convention=convention, name=f"hand_{convention}")
        for q in _q(10, 4):
            T = np.eye(4)
            for i in range(6):
                t = th[i] + q[i]
                T = T @ (rz(t) @ tr(a[i], d[i]) @ rx(al[i]) if convention == "standard"
                         else rx(al[i]) @ tr(a[i], 0) @ rz(t) @ tr(0, d[i]))
            np.testing.assert_allclose(robot.fk(q), T, atol=1e-13)


@pytest.mark.parametrize("convention,table,tip", [("standard", KR16_STANDARD, np.eye(4)),
                                                  ("modified", KR16_MODIFIED, RX_PI)])
def test_kr16_dh_table_equals_bundled_urdf(convention: str, table: dict, tip: np.ndarray) -> None:
    kr16 = Robot.kr16()
    robot = Robot.from_dh(**table, convention=convention, name=f"kr16_{convention}")
    Q = _q()
    np.testing.assert_allclose(RX_PI @ robot.fk(Q) @ tip, kr16.fk(Q), atol=1e-12)


def test_puma560_standard_and_modified_tables_agree() -> None:
    """Corke's standard table and Craig's modified one describe the same arm: base turned by pi
    about x and joint 1 counted the other way (Craig's z0 points down)."""
    std = Robot.from_dh(**_table(PUMA560_STANDARD), convention="standard", name="puma_std")
    mod = Robot.from_dh(**_table(PUMA560_MODIFIED), convention="modified", name="puma_mod")
    Q = _q()
    flip = np.array([-1.0, 1, 1, 1, 1, 1])
    np.testing.assert_allclose(std.fk(Q), RX_PI @ mod.fk(Q * flip), atol=1e-12)


def test_ur5_published_dh_equals_urdf() -> None:
    """UR's DH table against example-robot-data's URDF: base turned by pi about z (the ROS base
    convention), tool0 = DH frame 6; 1e-10 because that file rounds its angles."""
    d1, a2, a3, d4, d5, d6 = UR_DH["ur5"]
    robot = Robot.from_dh(a=[0, a2, a3, 0, 0, 0], alpha=[P2, 0, 0, P2, -P2, 0], d=[d1, 0, 0, d4, d5, d6], name="ur5_dh")
    urdf = Robot.from_urdf(erd_file("ur5_robot.urdf"))
    Q = _q()
    np.testing.assert_allclose(RZ_PI @ robot.fk(Q), urdf.fk(Q), atol=1e-10)


@pytest.mark.parametrize("name", sorted(OPW_ARMS))
def test_from_opw_equals_published_formula(name: str) -> None:
    p = OPW_ARMS[name]
    lim = np.radians(np.array(p["limits_deg"], float))
    robot = Robot.from_opw(*(p[k] for k in ("a1", "a2", "b", "c1", "c2", "c3", "c4")), offsets=p["offsets"],
                           signs=p["signs"], lower=lim[:, 0], upper=lim[:, 1], name=name)
    Q = _q()
    np.testing.assert_allclose(robot.fk(Q), opw_forward(name, Q), atol=1e-12)
    np.testing.assert_allclose(robot.lower, lim[:, 0])
    assert robot.default_solver() == "analytic"


@pytest.mark.parametrize("name", sorted(DH_ARMS))
def test_written_urdf_reads_the_same_in_yourdfpy(name: str) -> None:
    t = DH_ARMS[name]
    robot = Robot.from_dh(**_table(t), convention=t["convention"], name=name)
    assert robot.urdf_path is not None and robot.urdf_path.exists()
    y = yourdfpy.URDF.load(str(robot.urdf_path))
    names = robot.joint_names
    for q in _q(10, 1):
        y.update_cfg(dict(zip(names, q)))
        np.testing.assert_allclose(y.get_transform("tool0", "base_link"), robot.fk(q), atol=1e-12)
        np.testing.assert_allclose(robot.fk(q), dh_forward(**_table(t), q=q, convention=t["convention"]), atol=1e-12)
    assert all(lk.visuals for lk in y.robot.links if lk.name.startswith("link_"))


def test_from_dh_tool_path_and_limits(tmp_path) -> None:
    tool = np.eye(4)
    tool[2, 3] = 0.1
    path = tmp_path / "arm.urdf"
    robot = Robot.from_dh(**_table(DH_ARMS["xarm6"]), lower=[-6.28, -2.05, -3.92, -6.28, -1.69, -6.28],
                          upper=[6.28, 2.09, 0.19, 6.28, 3.14, 6.28], tool=tool, path=path, name="xarm6")
    assert robot.urdf_path == path and path.exists()
    q = np.array([0.1, -0.2, -0.5, 0.3, 0.4, 0.5])
    np.testing.assert_allclose(robot.fk(q), dh_forward(**_table(DH_ARMS["xarm6"]), q=q) @ tool, atol=1e-12)
    assert robot.upper[2] == pytest.approx(0.19)


@pytest.mark.parametrize("kwargs,match", [
    (dict(a=[0] * 5, alpha=[0] * 6, d=[0] * 6), "a must have six values"),
    (dict(a=[0] * 6, alpha=[0, 0, np.nan, 0, 0, 0], d=[0] * 6), r"alpha\[2\] = nan"),
    (dict(a=[0] * 6, alpha=[0] * 6, d=[0] * 6, convention="craig"), "convention must be"),
    (dict(a=[0] * 6, alpha=[0] * 6, d=[0] * 6, lower=[1] * 6, upper=[0] * 6), "lower limit 1.0 rad is above upper limit 0.0"),
    (dict(a="abc", alpha=[0] * 6, d=[0] * 6), "a must"),
])
def test_from_dh_refuses_bad_tables(kwargs: dict, match: str) -> None:
    with pytest.raises(InputError, match=match):
        Robot.from_dh(**kwargs)


def test_from_opw_refuses_bad_signs() -> None:
    with pytest.raises(InputError, match="signs must be"):
        Robot.from_opw(0.1, 0.1, 0, 0.5, 0.5, 0.5, 0.1, signs=[1, 1, 2, 1, 1, 1])
    with pytest.raises(InputError, match="c3"):
        Robot.from_opw(0.1, 0.1, 0, 0.5, 0.5, float("inf"), 0.1)
