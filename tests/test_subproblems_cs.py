"""The sine-cosine variants of the Paden-Kahan subproblems (kr16kin.ik.closed_form.subproblems_cs)
against their defining equations: seeded random data built from known angles; every known angle
must be among the solutions, every returned (sin, cos) pair a unit vector, and every solution must
satisfy the equation (scipy's rotation, not ours, checks it; helpers from tests/test_subproblems.py)."""

from __future__ import annotations

import numpy as np
from test_subproblems import N, R, T, angle_in, unit

from kr16kin.ik.closed_form import subproblems as sp
from kr16kin.ik.closed_form import subproblems_cs as cs


def angles(n: int, sa: float, ca: float, sb: float, cb: float) -> list[float]:
    for s, c in ((sa, ca), (sb, cb))[:n]:
        assert abs(s * s + c * c - 1.0) < 1e-14
    return [float(np.arctan2(s, c)) for s, c in ((sa, ca), (sb, cb))[:n]]


def test_sp1_sp4_sp3_sp2_as_sines_and_cosines():
    rng = np.random.default_rng(31)
    for _ in range(N):
        k, k2, h, p1 = unit(rng), unit(rng), unit(rng), rng.normal(size=3)
        t, t2 = rng.uniform(-np.pi, np.pi, 2)
        p2 = R(k, t) @ p1
        s, c = cs.sp1_cs(T(p1), T(p2), T(k))
        assert abs(s * s + c * c - 1.0) < 1e-14 and angle_in(float(np.arctan2(s, c)), [t], 1e-12)
        y, x = cs.sp1_args(T(p1), T(p2), T(k))
        assert angle_in(float(np.arctan2(y, x)), [t], 1e-12)
        y, x = cs.sp1_args_prep(T(p1), cs.sp1_prep(T(p2), T(k)), T(k))
        assert angle_in(float(np.arctan2(y, x)), [t], 1e-12)
        d = float(h @ p2)
        for double in (1e-7, 0.0):
            n, sa, ca, sb, cb, sine = cs.sp4_cs(T(h), T(p1), T(k), d, 1e-10, double)
            got = angles(n, sa, ca, sb, cb)
            assert n >= 1 and angle_in(t, got) and (n == 1 or sine >= double)
            for a in got:
                assert abs(h @ R(k, a) @ p1 - d) < 1e-12
        assert n < 2 or sine == sp.sp4(T(h), T(p1), T(k), d, 1e-10)[3]  # the angle variant's half-angle sine
        q = rng.normal(size=3)
        dist = float(np.linalg.norm(p2 - q))
        n, sa, ca, sb, cb, _ = cs.sp3_cs(T(p1), T(q), T(k), dist, 1e-10, 1e-7)
        got = angles(n, sa, ca, sb, cb)
        assert n >= 1 and angle_in(t, got)
        for a in got:
            assert abs(np.linalg.norm(R(k, a) @ p1 - q) - dist) < 1e-11
        x0 = rng.normal(size=3)
        np.testing.assert_allclose(cs.rot_apply(cs.rot_prep(T(k), T(x0)), np.cos(t), np.sin(t)), R(k, t) @ x0, atol=1e-14)
        np.testing.assert_allclose(cs.rot_cs(T(k), np.cos(t), np.sin(t), T(x0)), R(k, t) @ x0, atol=1e-14)
        p3 = R(k, -t) @ R(k2, t2) @ p1  # R(k, t) p3 = R(k2, t2) p1
        n, _, a, b = cs.sp2_cs(T(p3), T(p1), T(k), T(k2), 1e-10, 0.0)
        out = np.array([a, b])
        np.testing.assert_allclose(out[:n, 0] ** 2 + out[:n, 1] ** 2, 1.0, atol=1e-14)
        np.testing.assert_allclose(out[:n, 2] ** 2 + out[:n, 3] ** 2, 1.0, atol=1e-14)
        pairs = [(np.arctan2(out[i, 0], out[i, 1]), np.arctan2(out[i, 2], out[i, 3])) for i in range(n)]
        assert any(angle_in(t, [a]) and angle_in(t2, [b]) for a, b in pairs)
        for a, b in pairs:
            np.testing.assert_allclose(R(k, a) @ p3, R(k2, b) @ p1, atol=1e-10)


def test_sp5_as_sines_and_cosines():
    rng = np.random.default_rng(13)  # test_subproblems.test_sp5's data (the angles: atan2 of these pairs)
    out = np.empty((4, 6))
    for _ in range(N):
        _, p1, p2, p3 = rng.normal(size=(4, 3))
        k1, k2, k3 = unit(rng), unit(rng), unit(rng)
        t1, t2, t3 = rng.uniform(-np.pi, np.pi, 3)
        p0 = R(k2, t2) @ (p2 + R(k3, t3) @ p3) - R(k1, t1) @ p1  # (t1, t2, t3) solves it
        n = cs.sp5_cs(T(p0), T(p1), T(p2), T(p3), T(k1), T(k2), T(k3), out)
        assert 1 <= n <= 4
        for j in range(3):
            np.testing.assert_allclose(out[:n, 2 * j] ** 2 + out[:n, 2 * j + 1] ** 2, 1.0, atol=1e-14)
        a = np.arctan2(out[:n, 0::2], out[:n, 1::2])  # (n, 3): t1, t2, t3
        assert any(angle_in(t1, [a[i, 0]], 1e-6) and angle_in(t2, [a[i, 1]], 1e-6) and angle_in(t3, [a[i, 2]], 1e-6)
                   for i in range(n))
        for a1, a2, a3 in a:
            assert np.linalg.norm(p0 + R(k1, a1) @ p1 - R(k2, a2) @ (p2 + R(k3, a3) @ p3)) < 1e-6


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
    n, sa, ca, _, _, sine = cs.sp4_cs(T(h), T(p), T(k), 1.0, 1e-10, 0.0)  # an exact double root without the rule
    assert n == 1 and sine == 0.0 and (sa, ca) == (0.0, 1.0)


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
