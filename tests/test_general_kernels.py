"""The general 6R solver's compiled pieces against independent references: the line-vector identity of
Raghavan and Roth (a rigid motion moves a line's point and direction; its 14 quantities follow),
Rodrigues' formula by scipy, numpy's SVD and determinant, polynomials built from chosen roots, a
brute-force enumeration of windings, the solver's quick self-test against the union of all 12
eliminations, and the packed single-pose call against the general path.
"""

from __future__ import annotations

import numpy as np
from dh_arms import random_dh
from multistart import wrapped_distance
from scipy.spatial.transform import Rotation

from kr16kin import Robot
from kr16kin.ik.general import kernels as gk
from kr16kin.ik.general import eigen, linalg
from kr16kin.ik.general.elimination import line_vector, rotation_bases
from kr16kin.ik.registry import solver_for


def _motion(rng: np.random.Generator) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
    T[:3, 3] = rng.normal(size=3)
    return T


def test_line_apply_moves_lines() -> None:
    """``line_apply(T, f(p, l)) = f(R p + t, R l)`` for the 15 quantities of a line, linear in ``f``."""
    rng = np.random.default_rng(3)
    out = np.empty(15)
    for _ in range(20):
        T = _motion(rng)
        p, l = rng.normal(size=3), rng.normal(size=3)
        l /= np.linalg.norm(l)
        f = np.concatenate([p, l, [p @ p, p @ l], np.cross(p, l), (p @ p) * l - 2 * (p @ l) * p, [1.0]])
        linalg.line_apply(T, f, out)
        q, m = T[:3, :3] @ p + T[:3, 3], T[:3, :3] @ l
        moved = np.concatenate([q, m, [q @ q, q @ m], np.cross(q, m), (q @ q) * m - 2 * (q @ m) * q, [1.0]])
        np.testing.assert_allclose(out, moved, atol=1e-12)
        a, b = rng.normal(size=15), rng.normal(size=15)  # linear: also on vectors that are no line's
        oa, ob, oab = np.empty(15), np.empty(15), np.empty(15)
        linalg.line_apply(T, a, oa)
        linalg.line_apply(T, b, ob)
        linalg.line_apply(T, 2.0 * a - b, oab)
        np.testing.assert_allclose(oab, 2.0 * oa - ob, atol=1e-12)


def test_rotation_bases_and_mv_rot_are_rodrigues() -> None:
    """``(K0 + sin q K1 + cos q K2) f(p, l) = f(Rot(a, q) p, Rot(a, q) l)`` with scipy's rotation, and
    ``mv_rot`` is that product."""
    rng = np.random.default_rng(4)
    axes = rng.normal(size=(6, 3))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    K = rotation_bases(axes)
    out = np.empty(15)
    for k in range(6):
        q = rng.uniform(-np.pi, np.pi)
        R = Rotation.from_rotvec(q * axes[k]).as_matrix()
        p, l = rng.normal(size=3), axes[(k + 1) % 6]
        f = line_vector(p, l)
        parts = []
        for n in range(3):
            linalg.mv_rot(K[k, n], f, out)
            np.testing.assert_allclose(out, K[k, n] @ f, atol=1e-14)
            parts.append(out.copy())
        np.testing.assert_allclose(parts[0] + np.sin(q) * parts[1] + np.cos(q) * parts[2],
                                   line_vector(R @ p, R @ l), atol=1e-12)


def test_smallest_singular_value_and_det() -> None:
    rng = np.random.default_rng(5)
    A, G, x, y = np.empty((6, 7)), np.empty((6, 6)), np.empty(6), np.empty(6)
    for _ in range(20):
        # power iteration: from above, and converged when the smallest is well separated
        J = rng.normal(size=(6, 6)) @ np.diag(10.0 ** rng.uniform(-3, 1, 6))
        s = np.linalg.svd(J, compute_uv=False)
        assert s[-1] * (1 - 1e-6) <= linalg.smallest_singular_value(J, A, G, x, y) <= s[-2]
        U, V = (Rotation.random(random_state=int(rng.integers(2**31))).as_matrix() for _ in range(2))
        s = np.array([2.0, 1.0, 0.5, 0.2, 0.05, 10.0 ** rng.uniform(-4, -2)])
        J = np.kron(np.eye(2), U) @ np.diag(s) @ np.kron(np.eye(2), V).T
        assert abs(linalg.smallest_singular_value(J, A, G, x, y) - s[-1]) <= 1e-6 * s[-1]  # J^T J: eps kappa^2
        M = rng.normal(size=(12, 12))
        assert np.isclose(linalg.det(M.copy()), np.linalg.det(M), rtol=1e-10)
    J[:, 3] = J[:, 1]  # rank 5: numerically singular J^T J
    assert linalg.smallest_singular_value(J, A, G, x, y) == 0.0
    assert linalg.det(np.zeros((12, 12))) == 0.0


def _matched(roots: np.ndarray, wr: np.ndarray, wi: np.ndarray) -> float:
    """Largest distance (relative to 1 + |root|) from each chosen root to the nearest computed one, and back."""
    got = wr[1:] + 1j * wi[1:]
    d = np.abs(roots[:, None] - got[None, :]) / (1.0 + np.abs(roots[:, None]))
    return float(max(d.min(1).max(), d.min(0).max()))


def test_poly_roots_against_chosen_roots() -> None:
    """Laguerre with deflation and polishing finds the 16 roots of polynomials built from chosen roots
    (real, complex pairs, near-double, magnitudes 1e-2 to 1e2) to within 1e-6 (relative), or within 100
    times the companion's eigenvalues' (hqr) error where the roots are that ill-conditioned: none
    missed, none twice, conjugate pairs exact; on random coefficients, numpy's roots to 1e-8."""
    rng = np.random.default_rng(11)
    wr, wi, hr, hi = np.zeros(17), np.zeros(17), np.zeros(17), np.zeros(17)
    for trial in range(300):
        n_real = 2 * int(rng.integers(0, 9))
        real = rng.choice([-1, 1], n_real) * 10 ** rng.uniform(-2, 2, n_real)
        if trial % 3 == 0 and n_real >= 2:  # a near-double real root
            real[1] = real[0] * (1 + 1e-6)
        m = (16 - n_real) // 2
        pairs = rng.normal(size=m) * 3 + 1j * np.abs(rng.normal(size=m)) * 10 ** rng.uniform(-3, 0.5, m)
        roots = np.concatenate([real, pairs, pairs.conj()])
        poly = np.poly(roots).real[::-1] * 10 ** rng.uniform(-6, 6)  # poly[k]: the coefficient of x^k
        assert eigen.poly_roots(poly, 16, wr, wi)
        eigen.polish_roots(poly, 16, wr, wi)
        H = np.zeros((17, 17))
        H[1, 1:] = -poly[15::-1] / poly[16]
        H[np.arange(2, 17), np.arange(1, 16)] = 1.0
        eigen.balance(H, 16)
        assert eigen.hqr(H, 16, hr, hi)
        err, ref = _matched(roots, wr, wi), _matched(roots, hr, hi)
        assert err <= max(100 * ref, 1e-6), (trial, err, ref)
        x = wr[1:] + 1j * wi[1:]
        np.testing.assert_allclose(np.sort_complex(x), np.sort_complex(x.conj()), rtol=0, atol=1e-12)  # pairs
    for _ in range(50):  # random coefficients: numpy's roots (LAPACK's eigenvalues of the companion) as reference
        poly = rng.normal(size=17)
        assert eigen.poly_roots(poly, 16, wr, wi)
        eigen.polish_roots(poly, 16, wr, wi)
        assert _matched(np.roots(poly[::-1]), wr, wi) < 1e-8


def test_single_call_equals_the_general_path() -> None:
    """The packed single-pose call (``kernels.single``, one compiled entry) returns what the general path
    (``formulations=2``: the formulations, windings and labels in Python) returns, on random DH arms:
    the same solutions with labels, flags and residuals; beyond the reach bound, the same rejection."""
    rng = np.random.default_rng(5)
    for i in range(6):
        t = random_dh(rng)
        robot = Robot.from_dh(**{k: t[k] for k in ("a", "alpha", "d", "theta")}, name=f"single{i}")
        s = solver_for(robot, "general")
        for _ in range(3):
            T = robot.fk(rng.uniform(-np.pi, np.pi, 6))
            for limits in (True, False):
                a, b = s.solve(T, limits=limits), s.solve(T, limits=limits, formulations=2)
                assert len(a) > 0 and a.success and b.success
                for q in b.solutions:  # the second formulation adds nothing the first lacks
                    assert wrapped_distance(a.solutions, q).min() < 1e-6
                for q in a.solutions:
                    assert wrapped_distance(b.solutions, q).min() < 1e-6
                for q, r in zip(a.solutions, a):
                    assert np.abs(robot.fk(q) - T).max() < 1e-9 and r.within_limits and not r.singular
                assert [br.turn for br in a.branches] == [int(((q < 0) * (1 << np.arange(6))).sum()) for q in a.solutions]
        far = T.copy()
        far[:3, 3] *= 1e3
        r = s.solve(far)
        assert not r.success and len(r) == 0 and "out of reach" in r.message


def test_windings_kernel_against_enumeration() -> None:
    """Limits narrower than a turn (rows dropped, values on a limit) and wider (declined: -1)."""
    rng = np.random.default_rng(6)
    tol, two_pi = 1e-9, 2 * np.pi
    for case in range(30):
        n = int(rng.integers(0, 9))
        Q = rng.uniform(-np.pi, np.pi, (n, 6))
        lo, hi = rng.uniform(-3.5, -0.5, 6), rng.uniform(0.5, 3.5, 6)
        if n and case % 3 == 0:
            Q[0, 2] = hi[2] + 0.5 * tol - two_pi * (hi[2] > np.pi)  # within tol of a limit: clipped onto it
        res, smin = rng.uniform(0, 1e-12, (n, 2)), rng.uniform(0, 1e-5, n)
        wide = case % 5 == 4
        if wide:
            lo[1], hi[1] = -1.5 * two_pi, 1.5 * two_pi
        out = [np.empty((n, 6)), np.empty(n, np.int64), np.empty(n), np.empty(n), np.empty(n, np.bool_),
               np.empty(n, np.bool_), np.empty(n, np.int64)]
        k, clipped = gk.windings(Q, res, smin, lo, hi, True, tol, lo - 1e-7, hi + 1e-7, 1e-6, *out)
        rows, src, moved = [], [], False
        for i, q in enumerate(Q):
            opts = [[x + two_pi * m for m in range(-3, 4) if lo[j] - tol <= x + two_pi * m <= hi[j] + tol]
                    for j, x in enumerate(q)]
            if wide and any(len(o) > 1 for o in opts):
                break
            if all(len(o) == 1 for o in opts):
                v = np.array([o[0] for o in opts])
                rows.append(np.clip(v, lo, hi))
                src.append(i)
                moved |= bool(np.any(np.abs(rows[-1] - v) > 0))
        else:
            assert k == len(rows) and clipped == moved
            Qw, s = out[0][:k], out[1][:k]
            np.testing.assert_allclose(Qw, np.array(rows).reshape(-1, 6), atol=1e-12)
            assert list(s) == src
            np.testing.assert_array_equal(out[2][:k], res[s, 0])
            np.testing.assert_array_equal(out[5][:k], smin[s] < 1e-6)
            np.testing.assert_array_equal(out[6][:k], (Qw < 0) @ (1 << np.arange(6)))
            continue
        assert k == -1


def test_quick_self_test_keeps_every_solution() -> None:
    """On random arms the quick self-test keeps one formulation; it finds every solution that all 12
    eliminations together find (merged), and the generating configuration."""
    rng = np.random.default_rng(7)
    for i in range(4):
        t = random_dh(rng)
        robot = Robot.from_dh(**{k: t[k] for k in ("a", "alpha", "d", "theta")}, name=f"quick{i}")
        s = solver_for(robot, "general")
        assert s._forms_for(None) == s.formulations[:1]
        for _ in range(3):
            q0 = rng.uniform(-np.pi, np.pi, 6)
            T = robot.fk(q0)
            one = s.solve(T, limits=False).solutions
            every = s.solve(T, limits=False, formulations=12).solutions
            assert len(one) == len(every) and wrapped_distance(one, q0).min() < 1e-6
            assert all(wrapped_distance(one, q).min() < 1e-7 for q in every)


def test_explained_duplicates_need_no_cross_check() -> None:
    """Where the first formulation has more candidates than solutions (two real roots closer than the cluster
    tolerance, each taking two null vectors) but every root group has as many distinct solutions as roots
    (so the second candidates are not refined, or their duplicates are explained), no second formulation
    runs: on such poses of the GoFa and the xArm 6 every solution of a 1000-start search
    (tests/multistart.py, independent of the elimination) is returned, and every returned one reproduces
    the pose."""
    from dh_arms import DH_ARMS
    from multistart import multistart

    seen = 0
    for name in ("gofa5", "xarm6"):
        t = DH_ARMS[name]
        robot = Robot.from_dh(**{k: t[k] for k in ("a", "alpha", "d", "theta")}, convention=t["convention"], name=name)
        s = solver_for(robot, "general")
        rng = np.random.default_rng(0)
        lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
        for k, q0 in enumerate(rng.uniform(lo, hi, (20, 6))):
            T = robot.fk(q0)
            r = s.solve(T, limits=False)
            if len(r.info["formulations"]) != 1 or r.info["candidates"] <= r.info["geometric_solutions"]:
                continue
            seen += 1
            if seen > 4:
                break
            ref = multistart(robot, T, n_starts=1000, seed=k)
            assert len(ref) and all(wrapped_distance(r.solutions, q).min() < 1e-6 for q in ref), (name, k)
            assert np.abs(robot.fk(r.solutions) - T).max() < 1e-9
    assert seen >= 2  # the case is exercised


def test_pencil_determinant_by_blocks_against_numpy() -> None:
    """The elimination's 12 x 12 determinant samples by the pencil's block structure (the 6 x 9 block held
    twice, shifted by three columns) equal numpy's determinant of the assembled matrix, sign included."""
    from kr16kin.ik.general.elimination_kernel import _pencil_at, _pencil_det

    rng = np.random.default_rng(11)
    S, Wt, Wb, Z = np.empty((12, 12)), np.empty((6, 9)), np.empty((6, 9)), np.empty((6, 6))
    for _ in range(100):
        C = rng.normal(size=(3, 6, 9))
        M = np.zeros((3, 12, 12))
        M[:, :6, :9], M[:, 6:, 3:] = C, C
        t = rng.uniform(-np.pi, np.pi)
        _pencil_at(M, np.sin(t), np.cos(t), S)
        np.testing.assert_allclose(S[:6, :9], C[0] + np.sin(t) * C[1] + np.cos(t) * C[2], rtol=0, atol=1e-14)
        ref = np.linalg.det(S)
        assert abs(_pencil_det(M, np.sin(t), np.cos(t), Wt, Wb, Z) - ref) <= 1e-10 * abs(ref)
    C[:, :, 0] = C[:, :, 1]  # two equal columns of the top-only panel: exactly singular
    M[:, :6, :9], M[:, 6:, 3:] = C, C
    assert abs(_pencil_det(M, 0.3, np.sqrt(1 - 0.09), Wt, Wb, Z)) <= 1e-12
