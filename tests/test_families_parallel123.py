"""The family "axes 1-3 parallel, axes 5, 6 meeting" and its reversed form (kr16kin.ik.closed_form.parallel123):
EAIK's own system-test robots of the class (its ``THREE_PARALLEL_TWO_INTERSECTING``) converted here from
their H and P, seeded random arms of the class, EAIK as the peer on every pose, the detector on arms inside
and outside the family, singular poses, windings within limits, snapped models, single against batched."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hp_arms import hp_robot, random_hp

from kr16kin import Robot
from kr16kin.errors import KinematicsError
from kr16kin.ik.closed_form.detect import detect

EXACT = 1e-9
ex, ey, ez, zv = np.eye(3)[0], np.eye(3)[1], np.eye(3)[2], np.zeros(3)

#: EAIK CPP/Tests/System_Tests/6R/IK_system_tests_6R.cpp, as written there (H columns, P columns).
EAIK_ROBOTS = {
    "123_Parallel_56_Intersecting": (np.array([ey, ey, ey, ez, ex, ez]),
                                     np.array([zv, ex, ez - ex, -ex, ez + ey, ex, zv]), "parallel123"),
    "456_Parallel_12_Intersecting": (np.array([ez, ex, ez, ey, ey, ey]),
                                     np.array([zv, ex, ez + ey, -ex, ez - ex, ex, zv]), "parallel123_reversed"),
}


def wrapped(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``(len(A), len(B))`` largest joint difference mod 2 pi."""
    return np.abs(np.angle(np.exp(1j * (A[:, None, :] - B[None, :, :])))).max(-1)


def fk_error(robot: Robot, Q: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Largest entry of ``FK(q) - T`` by Pinocchio (through robot.fk_batch) for each row of ``Q``."""
    return np.abs(robot.fk_batch(Q) - T).max((1, 2)) if len(Q) else np.zeros(0)


def eaik_exact(H: np.ndarray, P: np.ndarray, robot: Robot, T: np.ndarray) -> tuple[str, np.ndarray]:
    """EAIK's kinematic class of the arm and its solutions of ``T`` that reproduce it to EXACT by Pinocchio
    (it also returns least-squares ones)."""
    from eaik.IK_HP import HPRobot

    e = HPRobot(H, P)
    Q = np.array(e.IK(T).Q, float).reshape(-1, 6)
    return e.getKinematicFamily(), Q[fk_error(robot, Q, T) < EXACT]


def _arms(tmp_path, kind: str, seed: int) -> list[tuple[str, np.ndarray, np.ndarray, Robot]]:
    rng = np.random.default_rng(seed)
    out = [(name, H, P, hp_robot(H, P, tmp_path, name)) for name, (H, P, k) in EAIK_ROBOTS.items() if k == kind]
    for k in range(3):
        H, P = random_hp(kind, rng)
        out.append((f"{kind}{k}", H, P, hp_robot(H, P, tmp_path, f"{kind}{k}")))
    return out


@pytest.mark.parametrize("kind", ["parallel123", "parallel123_reversed"])
def test_every_eaik_solution_found_and_every_solution_exact(kind, tmp_path):
    rng = np.random.default_rng(11 if kind == "parallel123" else 12)
    for name, H, P, robot in _arms(tmp_path, kind, 31):
        fam = detect(robot)
        assert fam.kind == kind and not fam.refined
        assert max(fam.snap.position, fam.snap.orientation) < 1e-12  # the model reproduces Pinocchio's FK
        assert robot.default_solver() == "analytic"
        for _ in range(8):
            q = rng.uniform(-np.pi, np.pi, 6)
            T = robot.fk(q)
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                r = robot.ik(T, limits=False)
            family, ref = eaik_exact(H, P, robot, T)
            assert family == "6R-THREE_PARALLEL_TWO_INTERSECTING"  # the peer's class of the arm
            assert len(ref) >= 1 and r.success and r.solver == "analytic"
            assert (fk_error(robot, r.solutions, T) < EXACT).all()
            assert wrapped(q[None], r.solutions).min() < 1e-8  # the generating configuration
            D = wrapped(ref, r.solutions)
            assert (D.min(1) < 1e-7).all(), f"{name}: an EAIK solution is missing"
            assert (D.min(0) < 1e-7).all(), f"{name}: a solution EAIK does not have"
            assert len(r.solutions) <= 8


@pytest.mark.parametrize("kind", ["parallel123", "parallel123_reversed"])
def test_batch_equals_single(kind, tmp_path):
    rng = np.random.default_rng(8)
    H, P = random_hp(kind, rng)
    robot = hp_robot(H, P, tmp_path, kind)
    T = robot.fk_batch(rng.uniform(-np.pi, np.pi, (20, 6)))
    b = robot.ik_batch(T, limits=False)
    for n in range(len(T)):
        single = robot.ik(T[n], limits=False).solutions
        got = b.solutions[n][b.valid[n]]
        assert len(got) == len(single) >= 1
        assert (wrapped(got, single).min(1) < 1e-9).all()
        assert (fk_error(robot, got, T[n]) < EXACT).all()


def test_windings_within_limits(tmp_path):
    # limits +-2 pi: every solution of limits=False in each of its windings inside the limits
    H, P, _ = EAIK_ROBOTS["123_Parallel_56_Intersecting"]
    robot = hp_robot(H, P, tmp_path, "wide", limit=2 * np.pi)
    rng = np.random.default_rng(4)
    for _ in range(3):
        T = robot.fk(rng.uniform(-np.pi, np.pi, 6))
        base = robot.ik(T, limits=False).solutions
        r = robot.ik(T)
        expected = sum(np.prod([((x + 2 * np.pi * np.arange(-3, 4) >= -2 * np.pi)
                                 & (x + 2 * np.pi * np.arange(-3, 4) <= 2 * np.pi)).sum() for x in q]) for q in base)
        assert len(r.solutions) == expected
        assert (np.abs(r.solutions) <= 2 * np.pi + 1e-12).all() and r.within_limits.all()
        assert (fk_error(robot, r.solutions, T) < EXACT).all()
        assert (wrapped(r.solutions, base).min(1) < 1e-12).all()
        b = robot.ik_batch(T[None])
        assert (wrapped(b.solutions[0][b.valid[0]], base).min(1) < 1e-12).all()


def test_axis_6_along_axes_1_to_3_keeps_the_seed_of_a6(tmp_path):
    # EAIK's robot: n = ey, axes 4, 5, 6 = ez, ex, ez; at q4 = 0, q5 = -pi/2 axis 6 points along n:
    # q6 and q1 + q2 + q3 are then not separately fixed (A6 free)
    H, P, _ = EAIK_ROBOTS["123_Parallel_56_Intersecting"]
    robot = hp_robot(H, P, tmp_path, "singular6")
    q = np.array([0.3, -0.4, 0.9, 0.0, -np.pi / 2, -0.6])
    T = robot.fk(q)
    r = robot.ik(T, limits=False, q_seed=q)
    assert r.success and (fk_error(robot, r.solutions, T) < EXACT).all()
    hit = wrapped(q[None], r.solutions)[0] < 1e-9
    assert hit.any() and r.singular[hit].all()
    seed = q.copy()
    seed[5] = 1.234  # another seed of A6: another point of the family, exact too
    r = robot.ik(T, limits=False, q_seed=seed)
    assert (fk_error(robot, r.solutions, T) < EXACT).all() and r.singular.all()
    assert np.isclose(r.solutions[:, 5], 1.234, atol=1e-12).any()
    b = robot.ik_batch(T[None], limits=False)
    assert b.valid[0].any() and (fk_error(robot, b.solutions[0][b.valid[0]], T) < EXACT).all()


def test_axis_5_along_axes_1_to_3_sets_a5_to_zero(tmp_path):
    # at q4 = pi/2 axis 5 (ex) points along n = ey: q5 and q1 + q2 + q3 are not separately fixed (A5 free, set to 0)
    H, P, _ = EAIK_ROBOTS["123_Parallel_56_Intersecting"]
    robot = hp_robot(H, P, tmp_path, "singular5")
    q = np.array([0.3, -0.4, 0.9, np.pi / 2, 0.7, -0.6])
    T = robot.fk(q)
    r = robot.ik(T, limits=False)
    assert r.success and (fk_error(robot, r.solutions, T) < EXACT).all()
    near = np.abs(np.angle(np.exp(1j * (r.solutions[:, 3] - np.pi / 2)))) < 1e-9
    assert near.any() and r.singular[near].all()
    assert np.abs(r.solutions[near, 4]).max() < 1e-9


def test_snapped_model_is_refined_to_the_exact_chain(tmp_path):
    rng = np.random.default_rng(6)
    H, P = random_hp("parallel123", rng)
    H[2] = H[2] + 2e-5 * np.cross(H[2], H[3])  # axis 3 off parallel by 2e-5 rad (a rounded vendor file)
    H[2] /= np.linalg.norm(H[2])
    robot = hp_robot(H, P, tmp_path, "snapped")
    fam = detect(robot)
    assert fam.kind == "parallel123" and fam.refined
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 6)
        T = robot.fk(q)
        r = robot.ik(T, limits=False)
        assert (fk_error(robot, r.solutions, T) < EXACT).all()
        assert wrapped(q[None], r.solutions).min() < 1e-8


def test_detector_refuses_arms_outside_the_class_and_keeps_the_other_families(kr16, tmp_path):
    rng = np.random.default_rng(17)
    H, P = random_hp("parallel123", rng)
    P[5] = P[5] + 1e-2 * np.cross(H[4], H[5]) / np.linalg.norm(np.cross(H[4], H[5]))  # axes 5, 6 miss by 1 cm
    with pytest.raises(KinematicsError, match=r"PARALLEL123: .*axes 5 and 6 do not meet: distance \(measured 0.01 m"):
        detect(hp_robot(H, P, tmp_path, "miss56"))
    # EAIK's 123_Parallel robot (axes 5, 6 do not meet): EAIK has no decomposition either
    H = np.array([ey, ey, ey, ez, ex, ez])
    P = np.array([zv, ex, ez - ex, -ex, ez + ey, ex + ey, zv])
    with pytest.raises(KinematicsError, match="axes 5 and 6 do not meet"):
        detect(hp_robot(H, P, tmp_path, "eaik123"))
    # a spherical wrist on axes 1-3 parallel: the wrist point on axis 4, a continuum or nothing
    H, P = random_hp("spherical_2_parallel", rng)
    H[0] = H[1]
    with pytest.raises(KinematicsError, match="the point where axes 5, 6 meet is on axis 4"):
        detect(hp_robot(H, P, tmp_path, "sph123"))
    assert detect(kr16).kind == "opw"
    kinds = {"spherical": "spherical", "spherical_2_parallel": "spherical", "spherical_2_intersecting": "spherical",
             "reversed": "spherical_reversed", "reversed_2_parallel": "spherical_reversed",
             "parallel3": "parallel3", "parallel3_reversed": "parallel3_reversed"}
    for kind, family in kinds.items():
        H, P = random_hp(kind, rng)
        assert detect(hp_robot(H, P, tmp_path, f"keep_{kind}")).kind == family


#: EAIK's 6R system-test robots (IK_system_tests_6R.cpp, H and P as written there): its class, our family.
EAIK_6R = {
    "puma": ([ez, -ey, -ey, ez, -ey, ez], [0.54864 * ez, -0.14224 * ey + 0.07493 * ez, 0.4318 * ex - 0.0254 * ey,
                                          0.0381 * ey + 0.3517 * ez, 0.080299 * ez, 0.05334 * ez, zv],
             "SPHERICAL_SECOND_TWO_PARALLEL", "opw"),
    "IRB6640": ([ez, ey, ey, ex, ey, ex], [0.32 * ex + 0.78 * ez, 1.075 * ez, 1.1425 * ex + 0.2 * ez, zv, zv, 0.2 * ex, zv],
                "SPHERICAL_SECOND_TWO_PARALLEL", "opw"),
    "spherical": ([ey, ez, ey, ex, ey, ex], [zv, ex + ez, ex + ez, ex + ez, zv, ex, zv],
                  "SPHERICAL_NO_PARALLEL_NO_INTERSECTING", "spherical"),
    "puma_reversed": ([ez, -ey, ez, -ey, -ey, ez], [zv, 0.05334 * ez, 0.080299 * ez, 0.0381 * ey + 0.3517 * ez,
                                                  0.4318 * ex - 0.0254 * ey, -0.14224 * ey + 0.07493 * ez, 0.54864 * ez],
                      "SPHERICAL_SECOND_TWO_PARALLEL", "spherical_reversed"),
    "spherical_reversed": ([ex, ey, ex, ey, ez, ey], [zv, ex, zv, ex + ez, ex + ez, ex + ez, zv],
                           "SPHERICAL_NO_PARALLEL_NO_INTERSECTING", "spherical_reversed"),
    "IRB6640_reversed": ([ex, ey, ex, ey, ey, ez], [zv, 0.2 * ex, zv, zv, 1.1425 * ex + 0.2 * ez, 1.075 * ez,
                                                    0.32 * ex + 0.78 * ez], "SPHERICAL_SECOND_TWO_PARALLEL", "spherical_reversed"),
    "UR5": ([ez, ey, ey, ey, -ez, ey], [0.089159 * ez, 0.13585 * ey, 0.425 * ex - 0.1197 * ey, 0.39225 * ex,
                                        0.093 * ey, -0.09465 * ez, zv], "THREE_INNER_PARALLEL", "ur"),
    "two_Sphericals": ([ey, -ez, -ey, -ey, -ez, ey], [0.0528192 * ex, zv, zv, 0.140253 * ex, zv, zv, zv],
                       "SPHERICAL_FIRST_TWO_INTERSECTING", "spherical"),
    "345_Parallel": ([ex, ez, ex, ex, ex, ez], [ex, ex + ey, ey, ey, ey, ey, ez], "THREE_INNER_PARALLEL", "parallel3_reversed"),
    "234_Parallel": ([ez, ex, ex, ex, ez, ex], [ez, ey, ey, ey, ey, ey + ex, ex], "THREE_INNER_PARALLEL", "parallel3"),
    **{k: (H, P, "THREE_PARALLEL_TWO_INTERSECTING", f) for k, (H, P, f) in EAIK_ROBOTS.items()},
}


@pytest.mark.parametrize("name", sorted(EAIK_6R))
def test_every_eaik_6r_test_robot_gets_a_closed_form(name, tmp_path):
    # each 6R robot of EAIK's system tests: EAIK's class as it reports it, and the family our detector finds
    from eaik.IK_HP import HPRobot

    H, P, eaik_class, family = EAIK_6R[name]
    H, P = np.array(H, float), np.array(P, float)
    assert HPRobot(H, P).getKinematicFamily() == "6R-" + eaik_class
    assert detect(hp_robot(H, P, tmp_path, name)).kind == family


def _smallest_singular_value(robot: Robot, q: np.ndarray, eps: float = 1e-6) -> float:
    """The smallest singular value of the Jacobian at ``q``, by central differences of Pinocchio's FK
    (the rotation part from the skew part of ``R(q + eps e_i) R(q - eps e_i)^T``)."""
    J = np.empty((6, 6))
    for i in range(6):
        d = np.zeros(6)
        d[i] = eps
        Tp, Tm = robot.fk(q + d), robot.fk(q - d)
        M = Tp[:3, :3] @ Tm[:3, :3].T
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps)
        J[3:, i] = np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]]) / (4 * eps)
    return float(np.linalg.svd(J, compute_uv=False)[-1])


@pytest.mark.parametrize("kind", ["parallel123", "parallel123_reversed"])
def test_only_singular_branches_are_flagged_singular(kind, tmp_path):
    # random configurations of random arms: a solution whose Jacobian is well conditioned is no
    # double root of subproblems 4 or 3 and has no free axis, so it must not be flagged singular
    # (the flag once read the sine of q4 and q6 where the double roots' sines were meant)
    rng = np.random.default_rng(21)
    checked = 0
    for k in range(2):
        H, P = random_hp(kind, rng)
        robot = hp_robot(H, P, tmp_path, f"{kind}{k}")
        for q in rng.uniform(-np.pi, np.pi, (10, 6)):
            r = robot.ik(robot.fk(q), limits=False)
            for got, flagged in zip(r.solutions, r.singular):
                if _smallest_singular_value(robot, got) > 1e-3:
                    assert not flagged, f"{kind}: a well-conditioned solution flagged singular"
                    checked += 1
    assert checked >= 40
    b = robot.ik_batch(robot.fk_batch(rng.uniform(-np.pi, np.pi, (20, 6))), limits=False)
    assert b.valid.any() and not b.singular[b.valid].any()
