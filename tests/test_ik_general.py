"""The general 6R solver (solver="general") against independent references: a multi-start numeric
search on Pinocchio's model (tests/multistart.py), the closed forms of the OPW and UR families,
the generating configuration of each pose, and Newton steps from a nearby exact arm.

Counts are chosen for the suite's time budget; the full 200 random arms x 10 poses against a
2000-start search is ``tools/bench_general.py --random-arms 200`` (tools/results/bench_general.md).
"""

from __future__ import annotations

import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
from arms import ARMS, FAMILY, load_arm
from dh_arms import DH_ARMS, OFFSET_WRIST, random_dh
from multistart import multistart, wrapped_distance

from kr16kin import Robot
from kr16kin.ik.general import elimination
from kr16kin.ik.result import POSITION_TOL
from kr16kin.ik.general import MAX_SOLUTIONS, GeneralBranch, GeneralSolver
from kr16kin.ik.registry import solver_for

#: A 6R arm (standard DH, nearly orthogonal twists) and a pose with 16 real solutions: found by a
#: search over random tables and poses with this solver (tools: random tables with twists near
#: +-90 deg, then a random walk on the pose that keeps the count); its 16 are checked here against
#: a multi-start search that knows nothing of the elimination.
SIXTEEN = {"a": [0.86, 0.235, 0.508, 0.153, 0.595, 0.895], "alpha": [-1.926, 1.44, -1.516, -1.602, -1.905, -1.517],
           "d": [-0.178, 0.386, -0.196, 0.004, 0.93, -0.768], "theta": [0.0] * 6,
           "q": [-1.343, 1.863, 1.78, 0.336, 2.504, 1.655]}


def _table(t: dict) -> dict:
    return {k: t[k] for k in ("a", "alpha", "d", "theta")}


@lru_cache(maxsize=None)
def _dh_robot(name: str) -> Robot:
    t = DH_ARMS[name]
    return Robot.from_dh(**_table(t), convention=t["convention"], name=name)


@lru_cache(maxsize=None)
def _family_robot(name: str) -> Robot:
    return load_arm(name, Path(tempfile.mkdtemp(prefix="kr16kin_general_")))


def _contains(Q: np.ndarray, q: np.ndarray, tol: float = 1e-6) -> bool:
    return len(Q) > 0 and float(wrapped_distance(Q, q).min()) < tol


def _check_pose(robot: Robot, q0: np.ndarray, n_starts: int, seed: int) -> tuple[int, int]:
    """General set vs generating configuration, residuals and the multi-start search."""
    T = robot.fk(q0)
    r = robot.ik(T, solver="general", limits=False)
    assert r.success
    assert len(r) <= MAX_SOLUTIONS
    assert r.position_residuals.max() <= POSITION_TOL and r.orientation_residuals.max() <= 1e-9
    assert _contains(r.solutions, q0), f"generating configuration {q0} not among {len(r)} solutions"
    ref = multistart(robot, T, n_starts=n_starts, seed=seed)
    missed = [q for q in ref if not _contains(r.solutions, q)]
    assert not missed, f"{len(missed)} of {len(ref)} multi-start solutions missing, e.g. {missed[0]}"
    assert len(np.unique(np.round(r.solutions, 6), axis=0)) == len(r)  # no duplicates
    return len(r), len(ref)


def test_random_arms_every_solution() -> None:
    """Random DH arms (lengths 0.05-1 m, random twists): 5 arms x 2 poses, 1000 starts each."""
    rng = np.random.default_rng(2024)
    total = found = 0
    for i in range(5):
        robot = Robot.from_dh(**_table(random_dh(rng)), name=f"random{i}")
        assert robot.default_solver() == "general"
        for k in range(2):
            n, m = _check_pose(robot, rng.uniform(-np.pi, np.pi, 6), 1000, seed=10 * i + k)
            total, found = total + n, found + m
    assert found > 10  # the search found more than the generating configurations


@pytest.mark.slow
def test_200_random_arms_x_10_poses_generating_configuration_and_residuals() -> None:
    """The issue's 200 random arms x 10 poses from random configurations: the generating
    configuration is always among the solutions, every solution reproduces the pose to 1e-9 (by
    Pinocchio's FK, not the solver's own residual), none is a duplicate, at most 16. (The
    multi-start comparison, thousands of starts per pose, runs on the sample above and in
    tools/bench_general.py.)"""
    rng = np.random.default_rng(200)
    worst, missed = 0.0, []
    for i in range(200):
        robot = Robot.from_dh(**_table(random_dh(rng)), name=f"r{i}")
        Q0 = rng.uniform(-np.pi, np.pi, (10, 6))
        for q0, T in zip(Q0, robot.fk_batch(Q0)):
            r = robot.ik(T, solver="general", limits=False)
            if not _contains(r.solutions, q0):
                missed.append((i, q0))
                continue
            assert len(r) <= MAX_SOLUTIONS
            assert len(np.unique(np.round(r.solutions, 6), axis=0)) == len(r)
            F = robot.fk_batch(r.solutions)
            worst = max(worst, float(np.abs(F[:, :3, 3] - T[:3, 3]).max()), float(np.abs(F[:, :3, :3] - T[:3, :3]).max()))
    assert not missed, f"generating configuration missed on {len(missed)} of 2000 poses, e.g. arm {missed[0]}"
    assert worst <= 1e-9


@pytest.mark.parametrize("name", OFFSET_WRIST)
def test_offset_wrist_arms_every_solution(name: str) -> None:
    robot = _dh_robot(name)
    assert robot.default_solver() == "general"
    rng = np.random.default_rng(7)
    for k in range(2):
        _check_pose(robot, rng.uniform(-np.pi, np.pi, 6), 1000, seed=k)


@pytest.mark.parametrize("name", ARMS)
def test_family_arms_same_sets_as_closed_form(name: str) -> None:
    """On every OPW and UR arm of the tests: the same solution set as the closed form, raw
    (one per solution mod 2 pi) and with every in-limit winding, and the same labels."""
    robot = _family_robot(name)
    assert robot.default_solver() == "analytic"
    rng = np.random.default_rng(11)
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    for _ in range(3):
        T = robot.fk(rng.uniform(lo, hi))
        for limits in (False, True):
            g = robot.ik(T, solver="general", limits=limits)
            c = robot.ik(T, solver="analytic", limits=limits)
            tol = 1e-8
            if limits:
                G, C = g.solutions, c.solutions
                dist = lambda A, b: np.abs(A - b).max(axis=1)  # noqa: E731 - windings count here
            else:
                G, C = g.solutions, np.unique(np.round(c.solutions, 9), axis=0)
                dist = wrapped_distance
            assert len(G) == len(C), (name, limits, len(G), len(C))
            for q in C:
                assert dist(G, q).min() < tol
        # labels: the closed form's rule, solution by solution (limits=True: windings matched exactly)
        for q, b in zip(g.solutions, g.branches):
            i = int(np.argmin(np.abs(c.solutions - q).max(axis=1)))
            assert b.name == c.branches[i].name and b.turn == c.branches[i].turn
    assert FAMILY[name] in ("opw", "ur")


def test_sixteen_real_solutions() -> None:
    """A 6R arm with 16 real solutions at one pose (found by search, see SIXTEEN): the solver
    returns 16, and so does a 3000-start search on its own."""
    robot = Robot.from_dh(**_table(SIXTEEN), name="sixteen")
    T = robot.fk(np.array(SIXTEEN["q"]))
    r = robot.ik(T, limits=False)
    assert len(r) == 16 and r.success
    ref = multistart(robot, T, n_starts=3000, seed=0)
    assert len(ref) == 16
    assert all(_contains(r.solutions, q) for q in ref)


@pytest.mark.parametrize("kind", ["parallel", "intersecting"])
def test_near_degenerate_arms(kind: str) -> None:
    """The KR 16-2 table with A2/A3 1e-6 rad off parallel, or the wrist axes 1e-6 m off meeting:
    every solution of the multi-start search, and every closed-form solution of the exact arm
    carried over by Newton steps, is among the general solver's."""
    from test_dh import KR16_STANDARD

    t = {k: list(v) for k, v in KR16_STANDARD.items()}
    if kind == "parallel":
        t["alpha"][1] += 1e-6
    else:
        t["a"][4] += 1e-6
    robot = Robot.from_dh(**t, name=f"kr16_{kind}")
    exact = Robot.from_dh(**KR16_STANDARD, name="kr16_exact")
    # 1e-6 off the family is within TOL.geometry_loose: the closed form runs on a snapped copy,
    # refined by Newton steps on this model; the general solver is asked for explicitly below
    assert exact.default_solver() == "analytic" and robot.default_solver() == "analytic" and robot.family.refined
    rng = np.random.default_rng(5)
    for k in range(2):
        q0 = rng.uniform(-2.5, 2.5, 6)
        _check_pose(robot, q0, 1000, seed=k)
        T = robot.fk(q0)
        g = robot.ik(T, solver="general", limits=False).solutions
        snapped = robot.ik(T, solver="analytic", limits=False).solutions  # the refined closed form: the same set
        assert len(snapped) == len(g) and all(_contains(g, q) for q in snapped)
        carried = 0
        for q in exact.ik(T, solver="analytic", limits=False).solutions:
            res = robot.ik(T, solver="numeric", q_seed=q, max_restarts=0)
            if res.success and wrapped_distance(res.solutions[:1], q)[0] < 1e-3:
                assert _contains(g, res.solutions[0])
                carried += 1
        assert carried >= 1


def test_joints_at_pi_and_at_the_offsets() -> None:
    """Configurations whose half-angle tangents are infinite (q = pi, and q = offset + pi for the
    eigen and power-product joints of the chosen formulation) are found."""
    robot = _dh_robot("xarm6")
    s: GeneralSolver = solver_for(robot, "general")
    F = s.formulations[0]
    cases = [np.array([np.pi, 0.3, -0.4, np.pi, 0.5, np.pi]), np.array([0.2, np.pi, -0.7, 0.4, np.pi, -0.3])]
    q = np.full(6, 0.4)
    pos = F.pos
    q[F.joints[pos[0]]] = F.phi_e[0] + np.pi
    q[F.joints[pos[1]]] = F.phi_b + np.pi
    q[F.joints[pos[2]]] = F.phi_c + np.pi
    cases.append(q)
    for q0 in cases:
        assert np.linalg.svd(robot.jacobian(q0), compute_uv=False)[-1] > 1e-3  # an isolated solution
        r = robot.ik(robot.fk(q0), limits=False)
        assert _contains(r.solutions, q0)


def test_eigenvector_route_and_singular_leading_matrix() -> None:
    """The fallback route (24 x 24 eigenproblem, elimination.candidates) finds the same set, also
    when the leading matrix is singular (a root at q_e = phi_e + pi: the next offset is used)."""
    robot = _dh_robot("gofa5")
    s: GeneralSolver = solver_for(robot, "general")
    F = s.formulations[0]
    q0 = np.array([0.2, -0.7, 0.9, 0.4, -1.1, 0.6])
    q0[F.joints[F.pos[0]]] = F.phi_e[0] + np.pi
    T = robot.fk(q0)
    Q, diag = elimination.candidates(F, T)
    Qr, res, _ = s._refine(T, Q)
    ok = (res[:, 0] < 1e-9) & (res[:, 1] < 1e-9)
    fast = robot.ik(T, limits=False).solutions
    assert _contains(Qr[ok], q0)
    assert all(_contains(Qr[ok], q) for q in fast)


def test_labels_on_general_arms() -> None:
    robot = _dh_robot("jaco")
    T = robot.fk(np.array([0.5, 2.9, 1.2, -0.6, 1.9, 0.3]))
    r = robot.ik(T, limits=False)
    assert len(r) >= 2
    for s in r:
        b = s.branch
        assert isinstance(b, GeneralBranch) and b.shoulder is None and b.status is None
        assert b.turn == sum(1 << j for j in range(6) if s.q[j] < 0)
        assert str(b).startswith(f"#{b.index} ")
    assert sorted(b.index for b in r.branches) == list(range(len(r)))


def test_windings_within_limits() -> None:
    """xArm 6 joints 1, 4, 6 span +-2 pi: every in-limit q + 2 pi k, nothing outside the limits."""
    t = DH_ARMS["xarm6"]
    lo = [-2 * np.pi, -2.059, -3.927, -2 * np.pi, -1.692, -2 * np.pi]
    hi = [2 * np.pi, 2.094, 0.191, 2 * np.pi, np.pi, 2 * np.pi]
    robot = Robot.from_dh(**_table(t), lower=lo, upper=hi, name="xarm6_limits")
    q0 = np.array([0.3, 0.2, -1.0, 0.7, 1.0, -0.4])
    raw = robot.ik(robot.fk(q0), limits=False).solutions
    r = robot.ik(robot.fk(q0))
    assert np.all(r.within_limits) and np.all(r.solutions >= np.array(lo) - 1e-12)
    expected = 0
    for q in raw:
        n = 1
        for j in range(6):
            n *= sum(1 for k in range(-2, 3) if lo[j] - 1e-10 <= q[j] + 2 * np.pi * k <= hi[j] + 1e-10)
        expected += n
    assert len(r) == expected and _contains(r.solutions, q0, 1e-9)


def test_ik_batch_general_arm() -> None:
    robot = _dh_robot("xarm6")
    rng = np.random.default_rng(3)
    Q0 = rng.uniform(-np.pi, np.pi, (12, 6))
    b = robot.ik_batch(robot.fk(Q0))
    assert b.solutions.shape == (12, MAX_SOLUTIONS, 6)
    for n in range(12):
        S = b.solutions[n][b.valid[n]]
        assert _contains(S, Q0[n])
        np.testing.assert_allclose(robot.fk(S), np.broadcast_to(robot.fk(Q0[n]), (len(S), 4, 4)), atol=1e-9)
        single = robot.ik(robot.fk(Q0[n]), limits=False).solutions
        assert len(single) == len(S) and all(_contains(S, q) for q in single)
    assert np.isnan(b.solutions[~b.valid]).all()
    # out=: the same arrays overwritten with another batch's result, as a fresh call gives it
    Q1 = rng.uniform(-np.pi, np.pi, (12, 6))
    fresh = robot.ik_batch(robot.fk(Q1))
    got = robot.ik_batch(robot.fk(Q1), out=b)
    assert got is b
    for f in ("solutions", "valid", "within_limits", "singular", "position_residuals", "orientation_residuals"):
        assert np.array_equal(getattr(got, f), getattr(fresh, f), equal_nan=True), f


def test_unreachable_pose_is_a_result() -> None:
    robot = _dh_robot("gofa5")
    T = np.eye(4)
    T[:3, 3] = [5.0, 0.0, 0.0]
    r = robot.ik(T)
    assert len(r) == 0 and not r.success and "out of reach" in r.message
