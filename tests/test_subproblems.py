"""Paden-Kahan subproblems returning angles (kr16kin.ik.closed_form.subproblems) and the quartic solver
against their defining equations: seeded random data built from known angles; every known angle must
be among the solutions and every solution must satisfy the equation (scipy's rotation, not ours,
checks it). The helpers here serve tests/test_subproblems_cs.py too (the sine-cosine variants)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kr16kin.ik.closed_form import subproblems as sp
from kr16kin.ik.closed_form.quartic import quartic_roots_into

N = 200


def R(k: np.ndarray, t: float) -> np.ndarray:
    return Rotation.from_rotvec(np.asarray(k) * t).as_matrix()


def unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def angle_in(t: float, ts: list[float], tol: float = 1e-8) -> bool:
    return any(abs(np.angle(np.exp(1j * (t - s)))) < tol for s in ts)


T = tuple


def test_sp1_sp4_sp3():
    rng = np.random.default_rng(11)
    for _ in range(N):
        k, h, p1 = unit(rng), unit(rng), rng.normal(size=3)
        t = rng.uniform(-np.pi, np.pi)
        p2 = R(k, t) @ p1
        assert angle_in(sp.sp1(T(p1), T(p2), T(k)), [t], 1e-12)
        d = float(h @ p2)
        n, ta, tb, _ = sp.sp4(T(h), T(p1), T(k), d, 1e-10)
        got = [ta, tb][:n]
        assert n >= 1 and angle_in(t, got)
        for s in got:
            assert abs(h @ R(k, s) @ p1 - d) < 1e-12
        q = rng.normal(size=3)
        dist = float(np.linalg.norm(p2 - q))
        n, ta, tb, _ = sp.sp3(T(p1), T(q), T(k), dist, 1e-10)
        got = [ta, tb][:n]
        assert n >= 1 and angle_in(t, got)
        for s in got:
            assert abs(np.linalg.norm(R(k, s) @ p1 - q) - dist) < 1e-11


def test_sp4_out_of_reach_and_degenerate_give_no_solution():
    k, h, p = np.array([0.0, 0, 1]), np.array([1.0, 0, 0]), np.array([1.0, 0, 0])
    assert sp.sp4(T(h), T(p), T(k), 1.5, 1e-10)[0] == 0  # |h . R p| <= 1
    assert sp.sp4(T(k), T(p), T(k), 0.0, 1e-10)[0] == 0  # h along k: h . R p constant (a continuum or none)
    n, ta, _, sine = sp.sp4(T(h), T(p), T(k), 1.0, 1e-10)
    assert n == 1 and sine == 0.0 and abs(ta) < 1e-12


def test_sp2():
    rng = np.random.default_rng(12)
    out = np.empty((2, 2))
    for _ in range(N):
        k1, k2, p2 = unit(rng), unit(rng), rng.normal(size=3)
        t1, t2 = rng.uniform(-np.pi, np.pi, 2)
        p1 = R(k1, -t1) @ R(k2, t2) @ p2
        n, _ = sp.sp2(T(p1), T(p2), T(k1), T(k2), 1e-10, out)
        assert any(angle_in(t1, [out[i, 0]]) and angle_in(t2, [out[i, 1]]) for i in range(n))
        for i in range(n):
            np.testing.assert_allclose(R(k1, out[i, 0]) @ p1, R(k2, out[i, 1]) @ p2, atol=1e-10)


def test_sp5():
    rng = np.random.default_rng(13)
    out = np.empty((4, 3))
    for _ in range(N):
        p0, p1, p2, p3 = rng.normal(size=(4, 3))
        k1, k2, k3 = unit(rng), unit(rng), unit(rng)
        t1, t2, t3 = rng.uniform(-np.pi, np.pi, 3)
        # choose p0 so that (t1, t2, t3) solves p0 + R1 p1 = R2 (p2 + R3 p3)
        p0 = R(k2, t2) @ (p2 + R(k3, t3) @ p3) - R(k1, t1) @ p1
        n = sp.sp5(T(p0), T(p1), T(p2), T(p3), T(k1), T(k2), T(k3), out)
        assert 1 <= n <= 4
        assert any(angle_in(t1, [out[i, 0]], 1e-6) and angle_in(t2, [out[i, 1]], 1e-6)
                   and angle_in(t3, [out[i, 2]], 1e-6) for i in range(n))
        for i in range(n):
            lhs = p0 + R(k1, out[i, 0]) @ p1
            rhs = R(k2, out[i, 1]) @ (p2 + R(k3, out[i, 2]) @ p3)
            assert np.linalg.norm(lhs - rhs) < 1e-6


@pytest.mark.parametrize("coeffs", [(1, -10, 35, -50, 24), (2, 0, -2, 0, 0), (1, 0, 0, 0, -1), (0, 1, -6, 11, -6)])
def test_quartic_real_roots_equal_numpys(coeffs):
    out = np.empty(4)
    n = sp.quartic_roots(*map(float, coeffs), out)
    ref = np.roots(np.trim_zeros(np.array(coeffs, float), "f"))
    ref = np.sort(ref[np.abs(ref.imag) < 1e-9].real)
    got = np.unique(np.round(out[:n], 9))
    np.testing.assert_allclose(got, np.unique(np.round(ref, 9)), atol=1e-8)


def test_sp6():
    rng = np.random.default_rng(14)
    out = np.empty((4, 2))
    for _ in range(N):
        h = np.array([unit(rng) for _ in range(4)])
        k = np.array([unit(rng), unit(rng)])
        p = rng.normal(size=(4, 3))
        t1, t2 = rng.uniform(-np.pi, np.pi, 2)
        d1 = h[0] @ R(k[0], t1) @ p[0] + h[1] @ R(k[1], t2) @ p[1]
        d2 = h[2] @ R(k[0], t1) @ p[2] + h[3] @ R(k[1], t2) @ p[3]
        n = sp.sp6(h, k, p, d1, d2, out)
        assert any(angle_in(t1, [out[i, 0]], 1e-6) and angle_in(t2, [out[i, 1]], 1e-6) for i in range(n))
        for i in range(n):
            s1, s2 = out[i]
            assert abs(h[0] @ R(k[0], s1) @ p[0] + h[1] @ R(k[1], s2) @ p[1] - d1) < 1e-6
            assert abs(h[2] @ R(k[0], s1) @ p[2] + h[3] @ R(k[1], s2) @ p[3] - d2) < 1e-6


def test_quartic_random_polynomials_equal_numpys():
    # products of two random quadratics (0, 2 or 4 real roots); numpy's companion-matrix roots as reference,
    # for quartic_roots and for quartic_roots_into (caller scratch) alike
    rng = np.random.default_rng(15)
    out, out2, cand = np.empty(4), np.empty(4), np.empty(4)
    for _ in range(500):
        p = np.polymul(rng.normal(size=3), rng.normal(size=3))
        ref = np.roots(p)
        ref = np.sort(ref[np.abs(ref.imag) < 1e-7].real)
        n = sp.quartic_roots(*map(float, p), out)
        n2 = quartic_roots_into(*map(float, p), cand, out2)
        assert n == n2 == len(ref)
        np.testing.assert_allclose(np.sort(out[:n]), ref, rtol=1e-7, atol=1e-8)
        np.testing.assert_allclose(np.sort(out2[:n2]), ref, rtol=1e-7, atol=1e-8)
