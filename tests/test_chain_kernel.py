"""The one compiled chain kernel (:mod:`kr16kin.chain.kernel`): pose, joint frames and Jacobian.

Oracle: Pinocchio on the same URDF (its forward kinematics and its geometric Jacobian at the TCP,
LOCAL_WORLD_ALIGNED, rotated into the base frame), at random configurations, the wrist-singular
one and the stretched arm; with and without a tool.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kr16kin import Robot
from kr16kin.chain import kernel as ck
from kr16kin.poses import from_kuka


def _chain(robot):
    return (np.ascontiguousarray(robot.joint_table.rodrigues), np.ascontiguousarray(robot.joint_axes),
            np.ascontiguousarray(robot.T_base_world), np.ascontiguousarray(robot.T_last_joint_tip @ robot.tool))


def _pinocchio(robot, q):
    """TCP pose in the base frame and the base-frame Jacobian, by Pinocchio alone."""
    m, d = robot.model, robot.model.createData()
    fid = robot.tip_frame_id
    pin.computeJointJacobians(m, d, q)
    pin.updateFramePlacements(m, d)
    M = d.oMf[fid].homogeneous @ robot.tool  # world <- TCP
    J = pin.getFrameJacobian(m, d, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)  # at the flange origin
    r = M[:3, 3] - d.oMf[fid].translation  # flange -> TCP (world axes): v_tcp = v + w x r
    Jt = J.copy()
    Jt[:3] = J[:3] - np.cross(r, J[3:].T).T
    Rb = robot.T_base_world[:3, :3]
    return robot.T_base_world @ M, np.vstack([Rb @ Jt[:3], Rb @ Jt[3:]])


@pytest.mark.parametrize("moved", [False, True])
def test_pose_frames_and_jacobian_against_pinocchio(moved):
    robot = Robot.kr16()
    if moved:  # a tool, so that F is not the flange
        robot = Robot.kr16(tool=from_kuka(10, 20, 150, 30, 10, -5))
    W, axes, Tb, F = _chain(robot)
    rng = np.random.default_rng(3)
    Q = rng.uniform(robot.lower, robot.upper, (40, 6))
    Q[0] = [0.3, -1.0, 1.2, 0.4, 0.0, 0.5]  # wrist singular
    Q[1] = [0.0, -np.pi / 2, 0.0, 0.0, 0.0, 0.0]
    T, J = np.empty((4, 4)), np.empty((6, 6))
    T2, z, o = np.empty((4, 4)), np.empty((6, 3)), np.empty((6, 3))
    out = np.empty((len(Q), 4, 4))
    ck.fk_batch(Q, W, Tb, F, out)
    for k, q in enumerate(Q):
        T_ref, J_ref = _pinocchio(robot, q)
        ck.jacobian(W, axes, Tb, F, q, T, J)
        ck.frames(W, axes, Tb, F, q, z, o, T2)
        assert np.abs(T - T_ref).max() < 1e-12 and np.abs(T2 - T_ref).max() < 1e-12
        assert np.abs(out[k] - T_ref).max() < 1e-12
        assert np.abs(J - J_ref).max() < 1e-11
        assert np.allclose(np.linalg.norm(z, axis=1), 1.0, atol=1e-14)  # unit joint axes
        for i in range(6):  # column i: z_i x (p - o_i) and z_i
            assert np.abs(J[3:, i] - z[i]).max() < 1e-14
            assert np.abs(J[:3, i] - np.cross(z[i], T[:3, 3] - o[i])).max() < 1e-14
