"""The sine-cosine variants of the Paden-Kahan subproblems (kr16kin.ik.closed_form.subproblems_cs)
against their defining equations: seeded random data built from known angles; every known angle
must be among the solutions, every returned (sin, cos) pair a unit vector, and every solution must
satisfy the equation (scipy's rotation, not ours, checks it)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from kr16kin.ik.closed_form import subproblems_cs as cs

N = 200
T = tuple


def R(k: np.ndarray, t: float) -> np.ndarray:
    return Rotation.from_rotvec(np.asarray(k) * t).as_matrix()


def unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def angle_in(t: float, ts: list[float], tol: float = 1e-8) -> bool:
    return any(abs(np.angle(np.exp(1j * (t - s)))) < tol for s in ts)


def angles(n: int, sa: float, ca: float, sb: float, cb: float) -> list[float]:
    for s, c in ((sa, ca), (sb, cb))[:n]:
        assert abs(s * s + c * c - 1.0) < 1e-14
    return [float(np.arctan2(s, c)) for s, c in ((sa, ca), (sb, cb))[:n]]


def test_sp1_sp4_sp3_as_sines_and_cosines():
    rng = np.random.default_rng(31)
    for _ in range(N):
        k, h, p1 = unit(rng), unit(rng), rng.normal(size=3)
        t = rng.uniform(-np.pi, np.pi)
        p2 = R(k, t) @ p1
        s, c = cs.sp1_cs(T(p1), T(p2), T(k))
        assert abs(s * s + c * c - 1.0) < 1e-14 and angle_in(float(np.arctan2(s, c)), [t], 1e-12)
        y, x = cs.sp1_args_prep(T(p1), cs.sp1_prep(T(p2), T(k)), T(k))
        assert angle_in(float(np.arctan2(y, x)), [t], 1e-12)
        d = float(h @ p2)
        n, sa, ca, sb, cb, sine = cs.sp4_cs(T(h), T(p1), T(k), d, 1e-10, 1e-7)
        got = angles(n, sa, ca, sb, cb)
        assert n >= 1 and angle_in(t, got) and (n == 1 or sine >= 1e-7)
        for a in got:
            assert abs(h @ R(k, a) @ p1 - d) < 1e-12
        q = rng.normal(size=3)
        dist = float(np.linalg.norm(p2 - q))
        n, sa, ca, sb, cb, _ = cs.sp3_cs(T(p1), T(q), T(k), dist, 1e-10, 1e-7)
        got = angles(n, sa, ca, sb, cb)
        assert n >= 1 and angle_in(t, got)
        for a in got:
            assert abs(np.linalg.norm(R(k, a) @ p1 - q) - dist) < 1e-11
        x0 = rng.normal(size=3)
        np.testing.assert_allclose(cs.rot_apply(cs.rot_prep(T(k), T(x0)), np.cos(t), np.sin(t)), R(k, t) @ x0, atol=1e-14)


def test_sp4_double_root_and_out_of_reach():
    k, h, p = np.array([0.0, 0, 1]), np.array([1.0, 0, 0]), np.array([1.0, 0, 0])
    assert cs.sp4_cs(T(h), T(p), T(k), 1.5, 1e-10, 1e-7)[0] == 0  # |h . R p| <= 1
    assert cs.sp4_cs(T(k), T(p), T(k), 0.0, 1e-10, 1e-7)[0] == 0  # h along k: a continuum or none
    # cos t = 1 - 1e-15: two roots +-4.5e-8 apart from 0 (a split by rounding): one double root at 0
    n, sa, ca, _, _, sine = cs.sp4_cs(T(h), T(p), T(k), 1.0 - 1e-15, 1e-10, 1e-7)
    assert n == 1 and sine == 0.0 and abs(np.arctan2(sa, ca)) < 1e-12
    n, sa, ca, sb, cb, sine = cs.sp4_cs(T(h), T(p), T(k), 1.0 - 1e-15, 1e-10, 0.0)  # a snapped model: kept apart
    assert n == 2
    np.testing.assert_allclose(sorted(angles(n, sa, ca, sb, cb)), [-np.arccos(1.0 - 1e-15), np.arccos(1.0 - 1e-15)], atol=1e-15)
    n, sa, ca, _, _, _ = cs.sp4_cs(T(h), T(p), T(k), -1.0, 1e-10, 1e-7)  # the other end: t = pi
    assert n == 1 and abs(abs(np.arctan2(sa, ca)) - np.pi) < 1e-12


def test_sp6_as_sines_and_cosines():
    rng = np.random.default_rng(34)
    out, wk = np.empty(16), np.empty(cs.SP6_WORK)
    for _ in range(N):
        h = [unit(rng) for _ in range(4)]
        k = [unit(rng), unit(rng)]
        p = list(rng.normal(size=(4, 3)))
        t1, t2 = rng.uniform(-np.pi, np.pi, 2)
        d1 = h[0] @ R(k[0], t1) @ p[0] + h[1] @ R(k[1], t2) @ p[1]
        d2 = h[2] @ R(k[0], t1) @ p[2] + h[3] @ R(k[1], t2) @ p[3]
        n = cs.sp6_cs(*map(T, h), *map(T, k), *map(T, p), d1, d2, out, wk)
        sols = out[:4 * n].reshape(n, 4)
        np.testing.assert_allclose(sols[:, 0] ** 2 + sols[:, 1] ** 2, 1.0, atol=1e-14)
        np.testing.assert_allclose(sols[:, 2] ** 2 + sols[:, 3] ** 2, 1.0, atol=1e-14)
        a1, a2 = np.arctan2(sols[:, 0], sols[:, 1]), np.arctan2(sols[:, 2], sols[:, 3])
        assert any(angle_in(t1, [a1[i]], 1e-6) and angle_in(t2, [a2[i]], 1e-6) for i in range(n))
        for s1, s2 in zip(a1, a2):
            assert abs(h[0] @ R(k[0], s1) @ p[0] + h[1] @ R(k[1], s2) @ p[1] - d1) < 1e-6
            assert abs(h[2] @ R(k[0], s1) @ p[2] + h[3] @ R(k[1], s2) @ p[3] - d2) < 1e-6


def test_quartic_roots_into_random_polynomials_equal_numpys():
    rng = np.random.default_rng(35)
    out, cand = np.empty(4), np.empty(4)
    for _ in range(300):
        p = np.polymul(rng.normal(size=3), rng.normal(size=3))
        ref = np.roots(p)
        ref = np.sort(ref[np.abs(ref.imag) < 1e-7].real)
        n = cs.quartic_roots_into(*map(float, p), cand, out)
        np.testing.assert_allclose(np.sort(out[:n]), ref, atol=1e-7)
