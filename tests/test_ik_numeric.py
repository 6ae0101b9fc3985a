"""The numeric solver (solver="numeric", Levenberg-Marquardt on Pinocchio Jacobians)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from kr16kin import Robot
from kr16kin.ik import get
from kr16kin.ik.numeric import LevenbergMarquardt, NumericSolver


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.kr16()


def test_registered():
    assert get("numeric") is NumericSolver


def test_error_jacobian_matches_finite_differences(robot):
    lm = LevenbergMarquardt(robot)
    rng = np.random.default_rng(0)
    for _ in range(3):
        q, qd = rng.uniform(robot.lower, robot.upper, (2, 6)) * 0.8
        M_d = lm.world_target(robot.fk(qd))
        for position in (False, True):
            e, J = lm._error(q, M_d, position, True)
            h = 1e-6
            J_fd = np.column_stack([(lm._error(q + h * np.eye(6)[i], M_d, position, False)[0]
                                     - lm._error(q - h * np.eye(6)[i], M_d, position, False)[0]) / (2 * h)
                                    for i in range(6)])
            np.testing.assert_allclose(J, J_fd, atol=1e-6)


def test_pose_error_is_the_se3_log(robot):
    lm = LevenbergMarquardt(robot)
    q, qd = np.array([0.1, -1.0, 0.8, 0.3, 0.5, 0.2]), np.array([0.2, -1.1, 0.9, 0.2, 0.6, 0.1])
    e, _ = lm._error(q, lm.world_target(robot.fk(qd)), False, False)
    M, M_d = pin.SE3(robot.fk(q)), pin.SE3(robot.fk(qd))
    np.testing.assert_allclose(e, pin.log6(M.actInv(M_d)).vector, atol=1e-12)


def test_mid_range_seed_solves_random_poses_to_1e10(robot):
    rng = np.random.default_rng(1)
    for q in rng.uniform(robot.lower, robot.upper, (25, 6)):
        T = robot.fk(q)
        # a restart budget, not the default 0.1 s time limit: the same answer on a loaded machine
        res = robot.ik(T, solver="numeric", position_tol=1e-10, orientation_tol=1e-10, max_restarts=50,
                       time_limit=60.0)
        assert res.success, res.message
        F = robot.fk_pinocchio(res.solutions[0])
        assert np.linalg.norm(F[:3, 3] - T[:3, 3]) <= 1e-10
        assert np.abs(F[:3, :3] - T[:3, :3]).max() <= 1e-10
        assert robot.within_limits(res.solutions[0])
        assert res.info["polished"] is False


def test_position_objective_ignores_orientation(robot):
    T = robot.fk(np.array([0.4, -1.3, 1.2, 0.0, 0.7, 0.0]))
    T2 = T.copy()
    T2[:3, :3] = np.eye(3)
    res = robot.ik(T2, solver="numeric", objective="position")
    assert res.success
    assert np.linalg.norm(robot.fk(res.solutions[0])[:3, 3] - T[:3, 3]) <= 1e-9


def test_seed_is_used_and_restarts_counted(robot):
    q = np.array([0.3, -1.2, 1.0, 0.4, 0.6, -0.5])
    res = robot.ik(robot.fk(q), solver="numeric", q_seed=q + 0.01, max_restarts=0)
    assert res.success and res.info["restarts"] == 0
    np.testing.assert_allclose(res.solutions[0], q, atol=1e-8)  # converges to the nearby solution


def test_unreachable_returns_best_with_reason(robot):
    T = np.eye(4)
    T[:3, 3] = [3.0, 0.0, 1.0]
    res = robot.ik(T, solver="numeric", max_restarts=3, time_limit=60.0)
    assert not res.success and len(res) == 1
    assert res.info["restarts"] == 3 and "exceeds tolerance" in res.message
    assert 1.0 < res.position_residuals[0] < 1.6
    res = robot.ik(T, solver="numeric", time_limit=0.02)
    assert not res.success and res.info["stop_reason"] == "time_limit"


@pytest.mark.parametrize("kw, match", [
    (dict(objective="joint"), "objective"),
    (dict(tol=0.0), "tol"),
    (dict(max_iterations=1.5), "max_iterations"),
    (dict(time_limit=float("inf")), "time_limit"),
    (dict(max_restarts=-1), "max_restarts"),
    (dict(position_tol=-1.0), "position_tol"),
])
def test_option_validation(robot, kw, match):
    with pytest.raises(ValueError, match=match):
        robot.ik(np.eye(4), solver="numeric", **kw)
