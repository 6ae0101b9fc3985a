"""The Bees Algorithm IK plugin (solver="bees"): results checked by FK and against the analytical solver."""

from __future__ import annotations

import numpy as np
import pytest

from kr16kin import Robot
from kr16kin.errors import InputError
from kr16kin.ik import available, get
from kr16kin.ik.bees import ORIENTATION_WEIGHT, BeesSolver, ik_fitness
from kr16kin.optim import BeesParameters


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.kr16()


def _poses(robot: Robot, n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [robot.fk(rng.uniform(robot.lower, robot.upper)) for _ in range(n)]


def _residuals(robot: Robot, q: np.ndarray, T: np.ndarray) -> tuple[float, float]:
    """Position [m] and rotation angle [rad] between FK(q) (Pinocchio) and T, computed here."""
    F = robot.fk_pinocchio(q)
    M = F[:3, :3].T @ T[:3, :3]
    s = np.linalg.norm([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]]) / 2
    return float(np.linalg.norm(F[:3, 3] - T[:3, 3])), float(np.arctan2(s, (np.trace(M) - 1) / 2))


def test_registered_through_the_entry_point():
    assert "bees" in available() and "numeric" in available()
    assert get("bees") is BeesSolver


def test_fitness_is_eq31_plus_weighted_rotation_angle(robot):
    rng = np.random.default_rng(0)
    T = robot.fk(rng.uniform(robot.lower, robot.upper))
    X = rng.uniform(robot.lower, robot.upper, size=(5, 6))
    fp, fo = ik_fitness(robot, T, "position")(X), ik_fitness(robot, T, "pose")(X)
    for x, a, b in zip(X, fp, fo):
        dp, th = _residuals(robot, x, T)
        assert a == pytest.approx(dp ** 2, rel=1e-12)
        assert b == pytest.approx(dp ** 2 + (ORIENTATION_WEIGHT * th) ** 2, rel=1e-9)


@pytest.mark.parametrize("objective", ["position", "pose"])
def test_pure_ba_reaches_1e6_verified_by_fk(robot, objective):
    for k, T in enumerate(_poses(robot, 3, seed=10)):
        res = robot.ik(T, solver="bees", objective=objective, seed=k)
        assert res.success, res.message
        assert res.info["polished"] is False and res.info["objective"] == objective
        assert robot.within_limits(res.solutions[0])
        dp, th = _residuals(robot, res.solutions[0], T)
        assert dp <= 1e-6
        if objective == "pose":
            assert th <= 1e-6
        h = res.info["history"]
        assert np.all(np.diff(h) <= 0) and h[-1] == res.info["fitness"]


@pytest.mark.parametrize("objective", ["position", "pose"])
def test_polish_reaches_1e10(robot, objective):
    for k, T in enumerate(_poses(robot, 4, seed=11)):
        res = robot.ik(T, solver="bees", objective=objective, polish=True, seed=k)
        assert res.success and res.info["polished"] is True
        dp, th = _residuals(robot, res.solutions[0], T)
        assert dp <= 1e-10
        if objective == "pose":
            assert th <= 1e-10


def _match(A: np.ndarray, B: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """For each row of A, whether some row of B equals it within tol [rad] (windings count)."""
    if len(B) == 0:
        return np.zeros(len(A), bool)
    return np.array([np.min(np.max(np.abs(B - a), axis=1)) <= tol for a in A])


def test_all_branches_recovers_the_analytic_in_limit_set(robot):
    for k, T in enumerate(_poses(robot, 4, seed=12)):
        ref = robot.ik(T, solver="analytic")
        res = robot.ik(T, solver="bees", all_branches=True, polish=True, seed=k)
        assert res.success and res.info["all_branches"] and res.info["polished"]
        assert len(ref) > 0
        assert _match(ref.solutions, res.solutions).all(), "a branch of the analytical set is missing"
        assert _match(res.solutions, ref.solutions).all(), "a BA solution is not in the analytical set"
        assert len(res) == len(ref)
        by_q = {tuple(np.round(q, 5)): b for q, b in zip(ref.solutions, ref.branches)}
        for q, b in zip(res.solutions, res.branches):
            assert by_q[tuple(np.round(q, 5))] == b
        assert np.all(res.within_limits) and np.all(res.position_residuals <= 1e-10)


def test_all_branches_pure_ba_solutions_verified_by_fk(robot):
    T = _poses(robot, 1, seed=13)[0]
    res = robot.ik(T, solver="bees", all_branches=True, seed=0)
    assert res.success and res.info["polished"] is False and len(res) >= 2
    for q in res.solutions:
        dp, th = _residuals(robot, q, T)
        assert dp <= 1e-6 and th <= 1e-6
    ref = robot.ik(T, solver="analytic")
    np.testing.assert_array_less(0, len(ref))
    # every pure-BA solution is one of the closed-form solutions (to BA precision)
    assert _match(res.solutions, ref.solutions, tol=1e-4).all()


def test_seeded_runs_are_identical(robot):
    T = _poses(robot, 1, seed=14)[0]
    a = robot.ik(T, solver="bees", seed=7, objective="position")
    b = robot.ik(T, solver="bees", seed=7, objective="position")
    assert np.array_equal(a.solutions, b.solutions)
    assert np.array_equal(a.info["history"], b.info["history"])
    c = robot.ik(T, solver="bees", seed=8, objective="position")
    assert not np.array_equal(a.solutions, c.solutions)


def test_unreachable_target_returns_best_with_reason(robot):
    T = np.eye(4)
    T[:3, 3] = [3.0, 0.0, 1.0]  # the KR 16-2 reaches about 1.6 m
    res = robot.ik(T, solver="bees", objective="position", max_evaluations=20_000)
    assert not res.success and len(res) == 1
    assert res.info["stop_reason"] == "max_evaluations" and res.info["evaluations"] <= 20_000
    assert "max_evaluations" in res.message
    dp, _ = _residuals(robot, res.solutions[0], T)
    assert res.position_residuals[0] == pytest.approx(dp, abs=1e-12)
    # the best found is the closest the arm gets: at least 3 m - reach away, not wildly more
    assert 1.0 < dp < 1.6
    res = robot.ik(T, solver="bees", time_limit=0.05, max_evaluations=10**9)
    assert not res.success and res.info["stop_reason"] == "time_limit"
    res = robot.ik(T, solver="bees", all_branches=True, polish=True)
    assert not res.success and len(res) == 0 and "no BA run converged" in res.message


def test_paper_preset_runs_and_reports_honestly(robot):
    T = _poses(robot, 1, seed=15)[0]
    res = robot.ik(T, solver="bees", objective="position", parameters="paper", max_evaluations=30_000)
    dp, _ = _residuals(robot, res.solutions[0], T)
    assert res.position_residuals[0] == pytest.approx(dp, abs=1e-12)
    assert res.success == (dp <= 1e-6)
    assert dp < 0.05  # it does approach the target


def test_q_seed_that_is_a_solution_is_kept(robot):
    q = np.array([0.3, -1.2, 1.0, 0.4, 0.6, -0.5])
    res = robot.ik(robot.fk(q), solver="bees", q_seed=q, max_evaluations=100)
    assert res.success and np.array_equal(res.solutions[0], q)


@pytest.mark.parametrize("kw, match", [
    (dict(objective="joint"), "objective"),
    (dict(polish="yes"), "polish"),
    (dict(all_branches=1), "all_branches"),
    (dict(max_evaluations=0), "max_evaluations"),
    (dict(time_limit=-1.0), "time_limit"),
    (dict(orientation_weight=float("nan")), "orientation_weight"),
    (dict(position_tol=0.0), "position_tol"),
    (dict(seed=1.5), "seed"),
    (dict(parameters="fast"), "preset"),
    (dict(parameters=3), "parameters"),
    (dict(retries=-1), "retries"),
])
def test_option_validation(robot, kw, match):
    with pytest.raises(ValueError, match=match):
        robot.ik(np.eye(4), solver="bees", **kw)


def test_invalid_ba_parameters_raise_value_error(robot):
    with pytest.raises(ValueError, match="n_elite"):
        robot.ik(np.eye(4), solver="bees", parameters=BeesParameters.preset("default", n_elite=9))
    with pytest.raises(InputError):
        robot.ik(np.eye(4), solver="bees", branch_evaluations=0, all_branches=True)
