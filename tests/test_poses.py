"""Poses: construction against Pinocchio/SciPy, KUKA XYZABC against a hand product, validation, distances."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given
from hypothesis import strategies as st

from kr16kin import InputError
from kr16kin.poses import (
    as_pose,
    as_poses,
    from_kuka,
    orientation_distance,
    pose,
    pose_distance,
    position_distance,
    to_kuka,
)


def Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def Ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def test_pose_rpy_matches_pinocchio():
    rpy = np.array([0.3, -0.7, 2.1])
    T = pose([1, 2, 3], rpy=rpy)
    np.testing.assert_allclose(T[:3, :3], pin.rpy.rpyToMatrix(rpy), atol=1e-15)
    np.testing.assert_allclose(T[:3, 3], [1, 2, 3])


def test_pose_quat_matches_pinocchio():
    q = np.array([0.1, -0.2, 0.3, 0.9])
    q /= np.linalg.norm(q)
    T = pose([0, 0, 0], quat=q)
    np.testing.assert_allclose(T[:3, :3], pin.Quaternion(q[3], q[0], q[1], q[2]).matrix(), atol=1e-15)


def test_pose_identity_and_errors():
    np.testing.assert_array_equal(pose([0, 0, 0]), np.eye(4))
    with pytest.raises(InputError, match="not both"):
        pose([0, 0, 0], rpy=[0, 0, 0], quat=[0, 0, 0, 1])
    with pytest.raises(InputError, match=r"xyz must have shape \(3,\), got \(2,\)"):
        pose([0, 0])
    with pytest.raises(InputError, match="zero norm"):
        pose([0, 0, 0], quat=[0, 0, 0, 0])
    with pytest.raises(InputError, match="NaN or inf"):
        pose([0, np.nan, 0])


angles = st.floats(-179.9, 179.9)


@given(x=st.floats(-3000, 3000), a=angles, b=st.floats(-89.9, 89.9), c=angles)
def test_kuka_round_trip(x, a, b, c):
    T = from_kuka(x, -x / 2, 100.0, a, b, c)
    np.testing.assert_allclose(T[:3, :3], Rz(np.radians(a)) @ Ry(np.radians(b)) @ Rx(np.radians(c)), atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [x / 1000, -x / 2000, 0.1], atol=1e-12)
    back = to_kuka(T)
    np.testing.assert_allclose(back, [x, -x / 2, 100.0, a, b, c], atol=1e-7)


def test_kuka_equals_urdf_rpy_reversed():
    a, b, c = 30.0, -20.0, 110.0
    np.testing.assert_allclose(from_kuka(0, 0, 0, a, b, c)[:3, :3], pose([0, 0, 0], rpy=np.radians([c, b, a]))[:3, :3],
                               atol=1e-15)


def test_kuka_gimbal_lock():
    T = from_kuka(0, 0, 0, 40, 90, 0)
    k = to_kuka(T)
    assert abs(k[4] - 90) < 1e-9 and k[5] == 0.0
    np.testing.assert_allclose(from_kuka(*k)[:3, :3], T[:3, :3], atol=1e-9)


def test_as_pose_validates():
    T = pose([0.1, 0.2, 0.3], rpy=[0.1, 0.2, 0.3])
    np.testing.assert_array_equal(as_pose(pin.SE3(T)), T)
    bad = T.copy()
    bad[0, 0] += 1e-3
    with pytest.raises(ValueError, match="not orthonormal"):
        as_pose(bad)
    mirror = T.copy()
    mirror[:3, 0] *= -1
    with pytest.raises(ValueError, match="det = -1"):
        as_pose(mirror)
    with pytest.raises(ValueError, match=r"4x4 .* got shape \(3, 3\)"):
        as_pose(np.eye(3))
    nan = T.copy()
    nan[1, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        as_pose(nan)
    batch = np.stack([T, T, bad])
    with pytest.raises(ValueError, match=r"\(pose 2\)"):
        as_poses(batch)
    assert as_poses(T).shape == (1, 4, 4)


def test_distances():
    A = pose([0, 0, 0])
    B = pose([0.3, 0.4, 0], rpy=[0, 0, 0.25])
    assert position_distance(A, B) == pytest.approx(0.5)
    assert orientation_distance(A, B) == pytest.approx(0.25)
    C = pose([0, 0, 0], rpy=[np.pi, 0, 0])
    assert orientation_distance(A, C) == pytest.approx(np.pi)
    tiny = pose([0, 0, 0], rpy=[1e-11, 0, 0])
    assert orientation_distance(A, tiny) == pytest.approx(1e-11, rel=1e-6)
    d = position_distance(np.stack([A, B]), A)
    np.testing.assert_allclose(d, [0, 0.5])
    assert pose_distance(A, B) == (pytest.approx(0.5), pytest.approx(0.25))


def test_rotation_angle_and_axis_angle_matrices_match_scipy():
    """The one rotation distance and the one Rodrigues helper against scipy's rotation vectors,
    including angles near 0 and near pi (where arccos-based formulas lose digits)."""
    from scipy.spatial.transform import Rotation

    from kr16kin.poses import axis_angle_matrices, rotation_angle

    rng = np.random.default_rng(7)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angles = np.concatenate([rng.uniform(-np.pi, np.pi, 200), [0.0, 1e-9, np.pi - 1e-9, np.pi]])
    R = axis_angle_matrices(axis, angles)
    assert np.abs(R - Rotation.from_rotvec(angles[:, None] * axis).as_matrix()).max() < 1e-14
    A = Rotation.random(200, random_state=8).as_matrix()
    th = rotation_angle(A, A @ R[:200])
    assert np.abs(th - np.abs(angles[:200])).max() < 1e-12
    assert abs(float(rotation_angle(np.eye(3), R[-3])) - 1e-9) < 1e-15
    assert abs(float(rotation_angle(np.eye(3), R[-2])) - (np.pi - 1e-9)) < 1e-12


# ---------------------------------------------------------------- from_kuka takes what to_kuka gives


def test_from_kuka_accepts_to_kukas_vector_and_batches():
    rng = np.random.default_rng(3)
    V = np.column_stack([rng.uniform(-2000, 2000, (50, 3)), rng.uniform(-179, 179, (50, 1)),
                         rng.uniform(-89, 89, (50, 1)), rng.uniform(-179, 179, (50, 1))])
    loop = np.array([from_kuka(*v) for v in V])  # the six-number form is the oracle
    assert np.array_equal(from_kuka(V), loop)  # (N, 6) -> (N, 4, 4)
    assert np.array_equal(from_kuka(V[7]), loop[7])  # (6,) -> (4, 4)
    assert np.abs(from_kuka(to_kuka(loop[7])) - loop[7]).max() < 1e-12  # to_kuka's output goes straight back
    assert np.abs(to_kuka(loop) - V).max() < 1e-9  # and to_kuka takes the batch
    assert from_kuka(np.empty((0, 6))).shape == (0, 4, 4)


@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros((3, 7)), np.zeros((2, 3, 6))])
def test_from_kuka_refuses_other_shapes(bad):
    with pytest.raises(InputError, match=r"\(6,\) or \(N, 6\)"):
        from_kuka(bad)


def test_from_kuka_refuses_a_partial_call():
    with pytest.raises(InputError, match="six values"):
        from_kuka(1.0, 2.0, 3.0)
