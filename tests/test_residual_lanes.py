"""The closed forms' residual check (:func:`kr16kin.ik.chain_kernels.residual_lanes`: up to 8 configurations
in SIMD lanes, the chain walked from a target-rotated frame, one lane per finite row) against Pinocchio.

Oracle: Pinocchio's forward kinematics on the same URDF (with a tool frame), the residuals as numpy
and scipy compute them from its poses, and the wrist point from its joint placements; rows missing
(NaN), rows sharing joints 1-3 (the two wrist branches of an arm posture), every count of rows.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from kr16kin import Robot
from kr16kin.ik.chain_kernels import LANE_WORK, chain_constants, residual_lanes
from kr16kin.ik.label_geometry import _geometry
from kr16kin.poses import from_kuka


def _pinocchio(robot, q):
    """TCP pose (base frame) and the wrist point in joint-1 coordinates, by Pinocchio alone."""
    m, d = robot.model, robot.model.createData()
    pin.forwardKinematics(m, d, q)
    pin.updateFramePlacements(m, d)
    T = robot.T_base_world @ d.oMf[robot.tip_frame_id].homogeneous @ robot.tool
    j1, j4 = (d.oMi[robot.joint_ids[k]].homogeneous for k in (0, 3))
    w = np.linalg.solve(j1, j4 @ np.append(_geometry(robot).wrist, 1.0))[:3]
    return T, w


def test_residuals_and_wrist_points_against_pinocchio():
    robot = Robot.kr16(tool=from_kuka(10, 20, 150, 30, 10, -5))
    c = chain_constants(robot)
    rng = np.random.default_rng(5)
    work = np.empty(LANE_WORK)
    checked = 0
    for k in range(40):
        n = k % 9  # every row count, 0 to 8
        Q = rng.uniform(robot.lower, robot.upper, (8, 6))
        Q[1::2, :3] = Q[0::2, :3]  # pairs sharing the arm posture, as the two wrist branches do
        Q[rng.random(8) < 0.25] = np.nan  # missing branches
        T_exact = _pinocchio(robot, rng.uniform(robot.lower, robot.upper, 6))[0]
        if k % 2:  # a target one of the rows reaches (residuals near zero), else an arbitrary pose
            q0 = next((q for q in Q[:n] if not np.isnan(q[0])), None)
            if q0 is not None:
                T_exact = _pinocchio(robot, q0)[0]
        target = np.ascontiguousarray(T_exact)
        res = np.full((8, 2), -1.0)
        w1 = np.full((8, 3), -1.0)
        residual_lanes(c, target, Q, n, res, w1, True, work)
        for m in range(n):
            if np.isnan(Q[m, 0]):
                assert np.isnan(res[m]).all()
                continue
            T, w = _pinocchio(robot, Q[m])
            pos = np.linalg.norm(T[:3, 3] - target[:3, 3])
            ori = Rotation.from_matrix(target[:3, :3].T @ T[:3, :3]).magnitude()
            assert abs(res[m, 0] - pos) < 1e-12 and abs(res[m, 1] - ori) < 1e-9, (k, m, res[m], pos, ori)
            assert np.abs(w1[m] - w).max() < 1e-12
            checked += 1
        assert (res[n:] == -1.0).all() and (w1[n:] == -1.0).all()  # rows past n untouched
    assert checked > 80


def test_exact_rows_measure_at_rounding_level():
    """Rows that reproduce their target give residuals of a few 1e-16 (what the tolerances compare)."""
    robot = Robot.kr16(tool=from_kuka(0, 0, 200, 0, 90, 0))
    c = chain_constants(robot)
    rng = np.random.default_rng(8)
    work = np.empty(LANE_WORK)
    worst = np.zeros(2)
    for _ in range(50):
        q = rng.uniform(robot.lower, robot.upper, 6)
        target = np.ascontiguousarray(_pinocchio(robot, q)[0])
        Q = np.repeat(q[None], 8, 0)
        Q[4:, 3:] += 2 * np.pi  # the same configuration a turn away on the wrist
        res = np.empty((8, 2))
        residual_lanes(c, target, Q, 8, res, res, False, work)
        worst = np.maximum(worst, res.max(0))
    assert worst[0] < 1e-14 and worst[1] < 1e-14
