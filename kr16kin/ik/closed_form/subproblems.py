"""Paden-Kahan subproblems 1-6, compiled scalar code over 3-tuples (Elias and Wen, IK-Geo, 2022).

The closed forms of :mod:`.spherical` are chains of these; every vector is a tuple
``(x, y, z)``, every axis ``k`` a unit vector, ``R(k, t)`` the rotation by ``t`` about ``k``:

* :func:`sp1` ``R(k, t) p1 = p2``: ``t = atan2(k x p1 . p2, -(k x (k x p1)) . p2)`` (one solution;
  the least-squares one when ``|p1| != |p2|``);
* :func:`sp4` ``h . R(k, t) p = d``: ``a_s sin t + a_c cos t = b``, ``t = atan2(a_s, a_c) +- acos(b / |a|)``
  (0, 1 (double root) or 2 solutions);
* :func:`sp3` ``|R(k, t) p1 - p2| = d``: :func:`sp4` with ``h = p2``, ``d' = (|p1|^2 + |p2|^2 - d^2) / 2``;
* :func:`sp2` ``R(k1, t1) p1 = R(k2, t2) p2``: ``t1`` by :func:`sp4` (``k2 . R(k1, t1) p1 = k2 . p2``),
  then ``t2`` by :func:`sp1`;
* :func:`sp5` ``p0 + R(k1, t1) p1 = R(k2, t2) (p2 + R(k3, t3) p3)``: the two cones' heights along
  ``k2`` must agree, a quartic in that height ``H`` (IK-Geo's derivation); each real root gives
  ``t1``, ``t3`` by the circle points of that height and ``t2`` by :func:`sp1`; up to 4;
* :func:`sp6` two equations ``h . R(k1, t1) p + h' . R(k2, t2) p' = d`` in the same two angles:
  linear in their sines and cosines, two conics over the null space, a quartic; up to 4.

:func:`rot_cs` rotates by an angle whose cosine and sine are known, so that a chain rotating
several vectors by one joint angle evaluates them once. The ``_cs`` variants (:func:`sp1_cs`,
:func:`sp2_cs`, :func:`sp3_cs`, :func:`sp4_cs`, :func:`sp5_cs`) return each angle as its cosine and
sine, taken algebraically from the ``atan2`` arguments (no trigonometric call), and :func:`sp1_yx`
the ``atan2`` arguments themselves: a kernel chains them through :func:`rot_cs` and reads its
angles at the end with one SIMD ``atan2`` (:func:`kr16kin.ik.chain_kernels.atan2_lanes`). The
quartic of subproblems 5 and 6 is :func:`.quartic.quartic_roots`.

Reachability: a ratio ``|b / |a||`` up to ``1 + reach`` counts as a double root (``reach`` is
``TOL.reach``, passed in); beyond, no solution. Degenerate data (``|a| = 0``: the subproblem
has a continuum of solutions or none) returns no solution, never NaN arithmetic.
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from .quartic import quartic_roots

__all__ = ["dot", "cross", "sub", "add", "scale", "rot", "rot_cs", "sp1", "sp1_yx", "sp1_cs", "unit_cs", "sp2", "sp2_cs", "sp3",
           "sp3_cs", "sp4", "sp4_cs", "sp5", "sp5_cs", "sp6", "quartic_roots"]


@njit(cache=True, error_model="numpy")
def dot(a, b):
    """``a . b``."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, error_model="numpy")
def cross(a, b):
    """``a x b``."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, error_model="numpy")
def sub(a, b):
    """``a - b``."""
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True, error_model="numpy")
def add(a, b):
    """``a + b``."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(cache=True, error_model="numpy")
def scale(s, a):
    """``s a``."""
    return (s * a[0], s * a[1], s * a[2])


@njit(cache=True, error_model="numpy")
def rot(k, t, x):
    """``R(k, t) x`` (Rodrigues)."""
    return rot_cs(k, math.cos(t), math.sin(t), x)


@njit(cache=True, error_model="numpy")
def rot_cs(k, c, s, x):
    """``R(k, t) x`` (Rodrigues) for ``c, s = cos t, sin t`` (``R(-k, t) = R(k, -t)``)."""
    kx = cross(k, x)
    d = dot(k, x) * (1.0 - c)
    return (x[0] * c + kx[0] * s + k[0] * d, x[1] * c + kx[1] * s + k[1] * d, x[2] * c + kx[2] * s + k[2] * d)


@njit(cache=True, error_model="numpy")
def sp1(p1, p2, k):
    """``t`` with ``R(k, t) p1 = p2`` (least squares when the two are not on one circle)."""
    kp = cross(k, p1)
    return math.atan2(dot(kp, p2), -dot(cross(k, kp), p2))


@njit(cache=True, error_model="numpy")
def sp1_yx(p1, p2, k):
    """:func:`sp1`'s ``atan2`` arguments ``(y, x)`` (not normalised): ``t = atan2(y, x)``."""
    kp = cross(k, p1)
    return dot(kp, p2), -dot(cross(k, kp), p2)


@njit(cache=True, error_model="numpy")
def unit_cs(y, x):
    """``(cos t, sin t)`` of ``t = atan2(y, x)``: ``(x, y) / hypot(x, y)``; ``(1, 0)`` at the origin
    (``atan2(0, 0) = 0``)."""
    r = math.sqrt(x * x + y * y)
    if not r > 0.0:
        return 1.0, 0.0
    return x / r, y / r


@njit(cache=True, error_model="numpy")
def sp1_cs(p1, p2, k):
    """``(cos t, sin t)`` of :func:`sp1`'s ``t``, without trigonometry (:func:`unit_cs`)."""
    y, x = sp1_yx(p1, p2, k)
    return unit_cs(y, x)


@njit(cache=True, error_model="numpy")
def sp4(h, p, k, d, reach):
    """``t`` with ``h . R(k, t) p = d``: ``(n, t_a, t_b, sine)``, ``n`` solutions (0, 1 double, 2)
    and ``sine`` the sine of the half-angle between the two (0 at a double root)."""
    kp = cross(k, p)
    a_s = dot(h, kp)
    a_c = -dot(h, cross(k, kp))
    b = d - dot(h, k) * dot(k, p)
    na = math.sqrt(a_s * a_s + a_c * a_c)
    if not na > 1e-14:
        return 0, 0.0, 0.0, 0.0
    r = b / na
    if not abs(r) <= 1.0 + reach:
        return 0, 0.0, 0.0, 0.0
    phi = math.atan2(a_s, a_c)
    if abs(r) >= 1.0:
        return 1, phi if r > 0 else phi + math.pi, 0.0, 0.0
    ac = math.acos(r)
    return 2, phi + ac, phi - ac, math.sqrt((1.0 - r) * (1.0 + r))


@njit(cache=True, error_model="numpy")
def sp4_cs(h, p, k, d, reach):
    """:func:`sp4` as cosines and sines, without trigonometry: ``(n, c_a, s_a, c_b, s_b, sine)``
    for its ``t_a``, ``t_b`` (``phi +- acos r`` by angle addition, ``cos phi, sin phi = a_c, a_s / |a|``,
    ``sin(acos r) = sine``); a missing root is ``(1, 0)``."""
    kp = cross(k, p)
    a_s = dot(h, kp)
    a_c = -dot(h, cross(k, kp))
    b = d - dot(h, k) * dot(k, p)
    na = math.sqrt(a_s * a_s + a_c * a_c)
    if not na > 1e-14:
        return 0, 1.0, 0.0, 1.0, 0.0, 0.0
    r = b / na
    if not abs(r) <= 1.0 + reach:
        return 0, 1.0, 0.0, 1.0, 0.0, 0.0
    cf, sf = a_c / na, a_s / na
    if abs(r) >= 1.0:
        return (1, cf, sf, 1.0, 0.0, 0.0) if r > 0 else (1, -cf, -sf, 1.0, 0.0, 0.0)
    sr = math.sqrt((1.0 - r) * (1.0 + r))
    return 2, cf * r - sf * sr, sf * r + cf * sr, cf * r + sf * sr, sf * r - cf * sr, sr


@njit(cache=True, error_model="numpy")
def sp3(p1, p2, k, d, reach):
    """``t`` with ``|R(k, t) p1 - p2| = d``: the returns of :func:`sp4`."""
    return sp4(p2, p1, k, 0.5 * (dot(p1, p1) + dot(p2, p2) - d * d), reach)


@njit(cache=True, error_model="numpy")
def sp3_cs(p1, p2, k, d, reach):
    """:func:`sp3` as cosines and sines: the returns of :func:`sp4_cs`."""
    return sp4_cs(p2, p1, k, 0.5 * (dot(p1, p1) + dot(p2, p2) - d * d), reach)


@njit(cache=True, error_model="numpy")
def sp2(p1, p2, k1, k2, reach, out):
    """``(t1, t2)`` with ``R(k1, t1) p1 = R(k2, t2) p2`` into ``out`` (2, 2); returns
    ``(n, sine)`` (``sine`` as in :func:`sp4`)."""
    n, ta, tb, sine = sp4(k2, p1, k1, dot(k2, p2), reach)
    for i in range(n):
        t1 = ta if i == 0 else tb
        out[i, 0] = t1
        out[i, 1] = sp1(p2, rot(k1, t1, p1), k2)
    return n, sine


@njit(cache=True, error_model="numpy")
def sp2_cs(p1, p2, k1, k2, reach, out):
    """:func:`sp2` as cosines and sines, without trigonometry: ``(cos t1, sin t1, cos t2, sin t2)``
    of each solution into ``out`` (2, 4); returns ``(n, sine)``."""
    n, ca, sa, cb, sb, sine = sp4_cs(k2, p1, k1, dot(k2, p2), reach)
    for i in range(n):
        c1, s1 = (ca, sa) if i == 0 else (cb, sb)
        c2, s2 = sp1_cs(p2, rot_cs(k1, c1, s1, p1), k2)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = c1, s1, c2, s2
    return n, sine


@njit(cache=True, error_model="numpy")
def _cone(p0, k, p, ps, k2):
    """IK-Geo's cone polynomials of one side of :func:`sp5`: ``|A x + p_s - H k2|^2 = -H^2 + P(H) +- sqrt(R(H))``,
    ``P = P1 H + P0``, ``R = R2 H^2 + R1 H + R0``."""
    kk2 = cross(k, k2)
    kkk2 = cross(k, kk2)
    nk2 = dot(kk2, kk2)
    kp = cross(k, p)
    nkp = dot(kp, kp)
    delta = dot(k2, ps)
    alpha = dot(p0, kkk2) / nk2
    beta = dot(p0, kk2) / nk2
    P1, P0 = -2.0 * alpha, nkp + dot(ps, ps) + 2.0 * alpha * delta
    f = (2.0 * beta) ** 2
    return P1, P0, -f, f * 2.0 * delta, f * (nkp * nk2 - delta * delta)


@njit(cache=True, error_model="numpy")
def sp5(p0, p1, p2, p3, k1, k2, k3, out):
    """``(t1, t2, t3)`` with ``p0 + R(k1, t1) p1 = R(k2, t2) (p2 + R(k3, t3) p3)`` into ``out``
    (4, 3); returns their number (at most 4). Needs ``k1``, ``k3`` not parallel to ``k2``.
    The angles of :func:`sp5_cs`'s cosines and sines."""
    cs = np.empty((4, 6))
    n = sp5_cs(p0, p1, p2, p3, k1, k2, k3, cs)
    for i in range(n):
        for j in range(3):
            out[i, j] = math.atan2(cs[i, 2 * j + 1], cs[i, 2 * j])
    return n


@njit(cache=True, error_model="numpy")
def sp5_cs(p0, p1, p2, p3, k1, k2, k3, out):
    """:func:`sp5`'s solutions as ``(cos t1, sin t1, cos t2, sin t2, cos t3, sin t3)`` into ``out``
    (4, 6), without trigonometry (``t1``, ``t3``: the circle points of the quartic's root, normalised;
    ``t2``: :func:`sp1_cs`); returns their number."""
    p1s = add(p0, scale(dot(k1, p1), k1))
    p3s = add(p2, scale(dot(k3, p3), k3))
    d1, d3 = dot(k2, p1s), dot(k2, p3s)
    P11, P10, R12, R11, R10 = _cone(p0, k1, p1, p1s, k2)
    P31, P30, R32, R31, R30 = _cone(p2, k3, p3, p3s, k2)
    # P13 = P1 - P3 (linear), RHS = R3 - R1 - P13^2 (quadratic), EQN = RHS^2 - 4 P13^2 R1 (quartic)
    e1, e0 = P11 - P31, P10 - P30
    s2, s1, s0 = e1 * e1, 2.0 * e1 * e0, e0 * e0  # P13^2
    h2, h1, h0 = R32 - R12 - s2, R31 - R11 - s1, R30 - R10 - s0
    a4 = h2 * h2 - 4.0 * s2 * R12
    a3 = 2.0 * h2 * h1 - 4.0 * (s2 * R11 + s1 * R12)
    a2 = h1 * h1 + 2.0 * h2 * h0 - 4.0 * (s2 * R10 + s1 * R11 + s0 * R12)
    a1 = 2.0 * h1 * h0 - 4.0 * (s1 * R10 + s0 * R11)
    a0 = h0 * h0 - 4.0 * s0 * R10
    roots = np.empty(4)
    nr = quartic_roots(a4, a3, a2, a1, a0, roots)
    kp1 = cross(k1, p1)
    kkp1 = cross(k1, kp1)
    kp3 = cross(k3, p3)
    kkp3 = cross(k3, kp3)
    a1x, a1y = dot(kp1, k2), -dot(kkp1, k2)  # A_1^T k2
    a3x, a3y = dot(kp3, k2), -dot(kkp3, k2)
    n1, n3 = a1x * a1x + a1y * a1y, a3x * a3x + a3y * a3y
    if not (n1 > 1e-24 and n3 > 1e-24):  # a circle's plane normal to k2: t1 or t3 free
        return 0
    n = 0
    for i in range(nr):
        H = roots[i]
        r1, r3 = n1 - (H - d1) ** 2, n3 - (H - d3) ** 2
        q1, q3 = math.sqrt(max(r1, 0.0)), math.sqrt(max(r3, 0.0))
        best, bs1, bs3 = 1e-6, 0.0, 0.0
        found = False
        for sg in range(4):
            g1 = 1.0 if sg < 2 else -1.0
            g3 = 1.0 if sg % 2 == 0 else -1.0
            c1 = ((H - d1) * a1x + g1 * q1 * a1y) / n1, ((H - d1) * a1y - g1 * q1 * a1x) / n1
            c3 = ((H - d3) * a3x + g3 * q3 * a3y) / n3, ((H - d3) * a3y - g3 * q3 * a3x) / n3
            v1 = add(add(scale(c1[0], kp1), scale(-c1[1], kkp1)), p1s)
            v3 = add(add(scale(c3[0], kp3), scale(-c3[1], kkp3)), p3s)
            x1, x3 = sub(v1, scale(H, k2)), sub(v3, scale(H, k2))
            err = abs(math.sqrt(dot(x1, x1)) - math.sqrt(dot(x3, x3)))
            if err < best:
                best, bs1, bs3, found = err, g1, g3, True
        if not found or n >= 4:
            continue
        c1 = ((H - d1) * a1x + bs1 * q1 * a1y) / n1, ((H - d1) * a1y - bs1 * q1 * a1x) / n1
        c3 = ((H - d3) * a3x + bs3 * q3 * a3y) / n3, ((H - d3) * a3y - bs3 * q3 * a3x) / n3
        v1 = add(add(scale(c1[0], kp1), scale(-c1[1], kkp1)), p1s)
        v3 = add(add(scale(c3[0], kp3), scale(-c3[1], kkp3)), p3s)
        out[n, 0], out[n, 1] = unit_cs(c1[0], c1[1])
        out[n, 2], out[n, 3] = sp1_cs(v3, v1, k2)
        out[n, 4], out[n, 5] = unit_cs(c3[0], c3[1])
        n += 1
    return n


@njit(cache=True, error_model="numpy")
def _quad_in_y(A, B, C, D, E, F, x):
    """Coefficients ``(a, b, c)`` of the conic ``A x^2 + B x y + C y^2 + D x + E y + F`` as a
    quadratic ``a y^2 + b y + c`` at a given ``x``."""
    return C, B * x + E, (A * x + D) * x + F


@njit(cache=True, error_model="numpy")
def _conic(a0, a1, b00, b01, b10, b11):
    """``|a + B xi|^2 - 1`` as ``A x^2 + B x y + C y^2 + D x + E y + F`` (``xi = (x, y)``)."""
    return (b00 * b00 + b10 * b10, 2.0 * (b00 * b01 + b10 * b11), b01 * b01 + b11 * b11,
            2.0 * (a0 * b00 + a1 * b10), 2.0 * (a0 * b01 + a1 * b11), a0 * a0 + a1 * a1 - 1.0)


@njit(cache=True, error_model="numpy")
def sp6(h, k, p, d1, d2, out):
    """``(t1, t2)`` with ``h0 . R(k0, t1) p0 + h1 . R(k1, t2) p1 = d1`` and
    ``h2 . R(k0, t1) p2 + h3 . R(k1, t2) p3 = d2`` (``h``, ``p`` (4, 3), ``k`` (2, 3) arrays) into
    ``out`` (4, 2); returns their number. Linear in ``x = (sin t1, cos t1, sin t2, cos t2)``:
    ``x = x_min + N xi`` over the 2-D null space, and the two unit circles are two conics in
    ``xi`` whose resultant is a quartic (IK-Geo's two-ellipse intersection)."""
    wk = np.empty(46)  # one allocation: A (2, 4), b, xm, the projector, the null space, two 4-vectors
    A = wk[0:8].reshape(2, 4)
    b = wk[8:10]
    for r in range(2):
        b[r] = d1 if r == 0 else d2
        for s in range(2):
            i = 2 * r + s
            kk = (k[s, 0], k[s, 1], k[s, 2])
            pp = (p[i, 0], p[i, 1], p[i, 2])
            hh = (h[i, 0], h[i, 1], h[i, 2])
            kp = cross(kk, pp)
            A[r, 2 * s] = dot(hh, kp)
            A[r, 2 * s + 1] = -dot(hh, cross(kk, kp))
            b[r] -= dot(hh, kk) * dot(kk, pp)
    g00, g01, g11 = 0.0, 0.0, 0.0  # G = A A^T (2x2), scalar code: numba's @ on tiny arrays calls BLAS
    for j in range(4):
        g00 += A[0, j] * A[0, j]
        g01 += A[0, j] * A[1, j]
        g11 += A[1, j] * A[1, j]
    det = g00 * g11 - g01 * g01
    if not abs(det) > 1e-20:
        return 0
    i00, i01, i11 = g11 / det, -g01 / det, g00 / det
    y0, y1 = i00 * b[0] + i01 * b[1], i01 * b[0] + i11 * b[1]
    xm = wk[10:14]
    Pr = wk[14:30].reshape(4, 4)  # the projector onto the null space, I - A^T G^-1 A
    for j in range(4):
        xm[j] = A[0, j] * y0 + A[1, j] * y1
        u0, u1 = i00 * A[0, j] + i01 * A[1, j], i01 * A[0, j] + i11 * A[1, j]
        for m in range(4):
            Pr[m, j] = (1.0 if m == j else 0.0) - (A[0, m] * u0 + A[1, m] * u1)
    Nn = wk[30:38].reshape(4, 2)
    j0, best = 0, -1.0
    for j in range(4):
        nj = Pr[j, 0] ** 2 + Pr[j, 1] ** 2 + Pr[j, 2] ** 2 + Pr[j, 3] ** 2
        if nj > best:
            j0, best = j, nj
    for m in range(4):
        Nn[m, 0] = Pr[j0, m] / math.sqrt(best)
    best = -1.0
    w = wk[38:42]  # set at j = 0 (best starts below any norm)
    u = wk[42:46]
    for j in range(4):
        d = Pr[j, 0] * Nn[0, 0] + Pr[j, 1] * Nn[1, 0] + Pr[j, 2] * Nn[2, 0] + Pr[j, 3] * Nn[3, 0]
        for m in range(4):
            u[m] = Pr[j, m] - d * Nn[m, 0]
        nu = u[0] ** 2 + u[1] ** 2 + u[2] ** 2 + u[3] ** 2
        if nu > best:
            best = nu
            for m in range(4):
                w[m] = u[m]
    for m in range(4):
        Nn[m, 1] = w[m] / math.sqrt(best)
    A1, B1, C1, D1, E1, F1 = _conic(xm[0], xm[1], Nn[0, 0], Nn[0, 1], Nn[1, 0], Nn[1, 1])
    A2, B2, C2, D2, E2, F2 = _conic(xm[2], xm[3], Nn[2, 0], Nn[2, 1], Nn[3, 0], Nn[3, 1])
    # quadratics in y with coefficients polynomial in x: a = C (const), b = E + B x, c = F + D x + A x^2;
    # the resultant (a1 c2 - a2 c1)^2 - (a1 b2 - a2 b1)(b1 c2 - b2 c1), coefficients lowest first
    ac0, ac1, ac2 = C1 * F2 - C2 * F1, C1 * D2 - C2 * D1, C1 * A2 - C2 * A1
    ab0, ab1 = C1 * E2 - C2 * E1, C1 * B2 - C2 * B1
    k0 = E1 * F2 - E2 * F1
    k1 = E1 * D2 + B1 * F2 - (E2 * D1 + B2 * F1)
    k2 = E1 * A2 + B1 * D2 - (E2 * A1 + B2 * D1)
    k3 = B1 * A2 - B2 * A1
    R0 = ac0 * ac0 - ab0 * k0
    R1 = 2.0 * ac0 * ac1 - (ab0 * k1 + ab1 * k0)
    R2 = ac1 * ac1 + 2.0 * ac0 * ac2 - (ab0 * k2 + ab1 * k1)
    R3 = 2.0 * ac1 * ac2 - (ab0 * k3 + ab1 * k2)
    R4 = ac2 * ac2 - ab1 * k3
    roots = np.empty(4)
    nr = quartic_roots(R4, R3, R2, R1, R0, roots)
    n = 0
    for i in range(nr):
        x = roots[i]
        qa, qb, qc = _quad_in_y(A1, B1, C1, D1, E1, F1, x)
        ra, rb, rc = _quad_in_y(A2, B2, C2, D2, E2, F2, x)
        den = ra * qb - qa * rb
        if abs(den) > 1e-12 * (abs(ra * qb) + abs(qa * rb) + 1e-300):
            y = (qa * rc - ra * qc) / den
        else:  # a common double root: the first quadratic's root that best fits the second
            disc = math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))
            y1, y2 = (-qb + disc) / (2.0 * qa), (-qb - disc) / (2.0 * qa)
            y = y1 if abs((ra * y1 + rb) * y1 + rc) < abs((ra * y2 + rb) * y2 + rc) else y2
        xs = (xm[0] + Nn[0, 0] * x + Nn[0, 1] * y, xm[1] + Nn[1, 0] * x + Nn[1, 1] * y,
              xm[2] + Nn[2, 0] * x + Nn[2, 1] * y, xm[3] + Nn[3, 0] * x + Nn[3, 1] * y)
        if not (abs(xs[0] ** 2 + xs[1] ** 2 - 1.0) < 1e-6 and abs(xs[2] ** 2 + xs[3] ** 2 - 1.0) < 1e-6):
            continue
        out[n, 0] = math.atan2(xs[0], xs[1])
        out[n, 1] = math.atan2(xs[2], xs[3])
        n += 1
    return n
