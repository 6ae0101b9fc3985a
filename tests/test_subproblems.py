"""Paden-Kahan subproblems (kr16kin.ik.closed_form.subproblems) against their defining equations:
seeded random data built from known angles; every known angle must be among the solutions and
every solution must satisfy the equation (scipy's rotation, not ours, checks it)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kr16kin.ik.closed_form import subproblems as sp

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


def test_cosine_sine_variants_solve_the_same_equations():
    # sp1_cs, sp1_yx, sp4_cs, sp3_cs, sp2_cs: unit (cos, sin) pairs (atan2 arguments for sp1_yx) whose
    # angles satisfy the defining equations (scipy's rotation), the known angle among them
    rng = np.random.default_rng(16)
    out = np.empty((2, 4))
    for _ in range(N):
        k, k2, h, p1 = unit(rng), unit(rng), unit(rng), rng.normal(size=3)
        t, t2 = rng.uniform(-np.pi, np.pi, 2)
        p2 = R(k, t) @ p1
        c, s = sp.sp1_cs(T(p1), T(p2), T(k))
        y, x = sp.sp1_yx(T(p1), T(p2), T(k))
        assert abs(c * c + s * s - 1) < 1e-15 and angle_in(np.arctan2(s, c), [t], 1e-12)
        assert angle_in(np.arctan2(y, x), [t], 1e-12)
        d = float(h @ p2)
        n, ca, sa, cb, sb, sine = sp.sp4_cs(T(h), T(p1), T(k), d, 1e-10)
        assert n >= 1 and sine == sp.sp4(T(h), T(p1), T(k), d, 1e-10)[3]
        got = [np.arctan2(sa, ca), np.arctan2(sb, cb)][:n]
        assert angle_in(t, got)
        for cc, ss in [(ca, sa), (cb, sb)][:n]:
            assert abs(cc * cc + ss * ss - 1) < 1e-14
            assert abs(h @ R(k, np.arctan2(ss, cc)) @ p1 - d) < 1e-12
        q = rng.normal(size=3)
        dist = float(np.linalg.norm(p2 - q))
        n, ca, sa, cb, sb, _ = sp.sp3_cs(T(p1), T(q), T(k), dist, 1e-10)
        got = [np.arctan2(sa, ca), np.arctan2(sb, cb)][:n]
        assert n >= 1 and angle_in(t, got)
        for a in got:
            assert abs(np.linalg.norm(R(k, a) @ p1 - q) - dist) < 1e-11
        p3 = R(k, -t) @ R(k2, t2) @ p1  # R(k, t) p3 = R(k2, t2) p1
        n, _ = sp.sp2_cs(T(p3), T(p1), T(k), T(k2), 1e-10, out)
        pairs = [(np.arctan2(out[i, 1], out[i, 0]), np.arctan2(out[i, 3], out[i, 2])) for i in range(n)]
        assert any(angle_in(t, [a]) and angle_in(t2, [b]) for a, b in pairs)
        for a, b in pairs:
            np.testing.assert_allclose(R(k, a) @ p3, R(k2, b) @ p1, atol=1e-10)
    n, ca, sa, _, _, sine = sp.sp4_cs((1.0, 0, 0), (1.0, 0, 0), (0, 0, 1.0), 1.0, 1e-10)  # a double root
    assert n == 1 and sine == 0.0 and (ca, sa) == (1.0, 0.0)
    assert sp.sp4_cs((1.0, 0, 0), (1.0, 0, 0), (0, 0, 1.0), 1.5, 1e-10)[0] == 0  # out of reach
    assert sp.sp4_cs((0, 0, 1.0), (1.0, 0, 0), (0, 0, 1.0), 0.0, 1e-10)[0] == 0  # degenerate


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
    # products of two random quadratics (0, 2 or 4 real roots); numpy's companion-matrix roots as reference
    rng = np.random.default_rng(15)
    out = np.empty(4)
    for _ in range(500):
        p = np.polymul(rng.normal(size=3), rng.normal(size=3))
        ref = np.roots(p)
        ref = np.sort(ref[np.abs(ref.imag) < 1e-7].real)
        n = sp.quartic_roots(*map(float, p), out)
        got = np.sort(out[:n])
        assert n == len(ref)
        np.testing.assert_allclose(got, ref, rtol=1e-7, atol=1e-8)
