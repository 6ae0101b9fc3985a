"""The general 6R solver's compiled pieces against independent references: the line-vector identity of
Raghavan and Roth (a rigid motion moves a line's point and direction; its 14 quantities follow),
Rodrigues' formula by scipy, numpy's SVD and determinant, a brute-force enumeration of windings, and
the solver's quick self-test against the union of all 12 eliminations.
"""

from __future__ import annotations

import numpy as np
from dh_arms import random_dh
from multistart import wrapped_distance
from scipy.spatial.transform import Rotation

from kr16kin import Robot
from kr16kin.ik.general import kernels as gk
from kr16kin.ik.general import linalg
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
