"""Paden-Kahan subproblems returning the sines and cosines of their angles, not the angles, and the
3-vector helpers every subproblem kernel uses (compiled scalar code over 3-tuples ``(x, y, z)``).

A kernel that chains subproblems needs each angle's cosine and sine for the next rotation, and
the angle itself only at the end: the variants here return the unit vector ``(sin t, cos t)``
(always in that order, that of ``atan2(y, x)``'s arguments) the angle would have been read from,
taken algebraically from the ``atan2`` arguments (no trigonometric call), so that a kernel reads
all its angles at the end with one SIMD ``atan2`` over lanes (:func:`kr16kin.ik.chain_kernels.atan2_lanes`).
:mod:`.subproblems` gives the angles themselves (each an ``atan2`` of these).

* :func:`stack_scratch`: a kernel's scratch floats on its stack frame (no heap allocation);
* :func:`dot`, :func:`cross`, :func:`sub`, :func:`add`, :func:`scale`, :func:`neg`, :func:`vec`;
  :func:`rot_cs` ``R(k, t) x`` (Rodrigues) from ``cos t, sin t``; :func:`rot_prep` / :func:`rot_apply`
  the same for a fixed ``x`` and many angles; :func:`pose_rows`, :func:`pose_inverse`, :func:`rot_rows`;
* :func:`unit` ``(y, x) / |(y, x)|``: the sine and cosine of ``atan2(y, x)`` (``(0, 1)`` at the origin,
  where ``atan2`` gives 0);
* :func:`sp1_args`, :func:`sp1_cs` (``R(k, t) p1 = p2``): subproblem 1's ``atan2`` arguments and their
  :func:`unit` (:func:`sp1_prep` / :func:`sp1_args_prep`: for one ``p2`` and many ``p1``);
* :func:`sp4_cs` (``h . R(k, t) p = d``), :func:`sp3_cs` (``|R(k, t) p1 - p2| = d``): the two solutions
  ``t = atan2(a_s, a_c) +- acos(r)`` as ``(n, sin t_a, cos t_a, sin t_b, cos t_b, sine)`` by the
  angle-sum formulas; a ratio ``|r|`` up to ``1 + reach`` is a double root, and so is a pair whose
  half-angle sine is under the ``double`` argument (``TOL.double_root`` on the exact models of the
  OPW, UR and parallel kernels; 0, no such rule, in the spherical kernel and on snapped models);
  :func:`sp4_prep` / :func:`sp4_solve`, :func:`sp3_prep` / :func:`sp3_solve`: the same split into what
  a kernel computes once per pose and what it computes per branch;
* :func:`sp2_cs` (``R(k1, t1) p1 = R(k2, t2) p2``): subproblem 4 then 1, ``(sin t1, cos t1, sin t2, cos t2)``
  of up to 2 solutions, as tuples;
* :func:`sp5_cs` (``p0 + R(k1, t1) p1 = R(k2, t2) (p2 + R(k3, t3) p3)``): IK-Geo's quartic in the
  cones' common height, ``(sin t1, cos t1, sin t2, cos t2, sin t3, cos t3)``, up to 4;
* :func:`sp6_cs` (two equations ``h . R(k1, t1) p + h' . R(k2, t2) p' = d``): linear in the sines and
  cosines, two conics over the null space, a quartic; ``(sin t1, cos t1, sin t2, cos t2)``, up to 4,
  caller-provided scratch (no allocation).

The quartics are :func:`.quartic.quartic_roots_into`'s. Degenerate data (``|a| = 0``: a continuum of
solutions or none) returns no solution, never NaN arithmetic.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ...jit import njit
from .quartic import quartic_roots, quartic_roots_into

__all__ = ["stack_scratch", "dot", "cross", "sub", "add", "scale", "neg", "vec", "rot_cs", "rot_prep", "rot_apply", "pose_rows",
           "pose_inverse", "rot_rows", "unit", "sp1_args", "sp1_prep", "sp1_args_prep", "sp1_cs", "sp4_prep", "sp4_solve",
           "sp4_cs", "sp3_prep", "sp3_solve", "sp3_cs", "sp2_prep", "sp2_solve", "sp2_cs", "sp5_cs", "sp6_cs", "SP6_WORK"]

#: Floats of :func:`sp6_cs`'s scratch ``wk``.
SP6_WORK = 54


@intrinsic
def _stack_floats(typingctx, n):
    """A pointer to ``n`` (a compile-time constant) uninitialised floats on the caller's stack frame."""
    if not isinstance(n, types.IntegerLiteral):
        return None

    def codegen(context, builder, signature, args):
        return cgutils.alloca_once(builder, context.get_value_type(types.float64), size=n.literal_value)

    return types.CPointer(types.float64)(n), codegen


@njit(cache=True, inline="always", error_model="numpy")
def stack_scratch(n):
    """``n`` (a compile-time constant) uninitialised floats on the stack of the compiled function that
    calls this (inlined into it): a kernel's per-call scratch without ``np.empty``'s heap allocation
    (30-60 ns a call). The array must not outlive that call (no reference kept, none returned)."""
    return numba.carray(_stack_floats(n), n)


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


@njit(cache=True, inline="always", error_model="numpy")
def neg(a):
    """``-a``."""
    return (-a[0], -a[1], -a[2])


@njit(cache=True, inline="always", error_model="numpy")
def vec(a, i):
    """``(a[i], a[i + 1], a[i + 2])`` of a flat array (a row of a constants field, without a ``reshape`` view)."""
    return (a[i], a[i + 1], a[i + 2])


@njit(cache=True, error_model="numpy")
def rot_cs(k, c, s, x):
    """``R(k, t) x`` (Rodrigues) for ``c, s = cos t, sin t`` (``R(-k, t) = R(k, -t)``)."""
    kx = cross(k, x)
    d = dot(k, x) * (1.0 - c)
    return (x[0] * c + kx[0] * s + k[0] * d, x[1] * c + kx[1] * s + k[1] * d, x[2] * c + kx[2] * s + k[2] * d)


@njit(cache=True, inline="always", error_model="numpy")
def rot_prep(k, x):
    """``(x, k x x, (k . x) k)``: what :func:`rot_apply` needs to rotate a fixed ``x`` about ``k`` by many angles."""
    return x, cross(k, x), (dot(k, x) * k[0], dot(k, x) * k[1], dot(k, x) * k[2])


@njit(cache=True, inline="always", error_model="numpy")
def rot_apply(pre, c, s):
    """``R(k, t) x`` (Rodrigues) from :func:`rot_prep`'s ``pre`` and ``c, s = cos t, sin t``."""
    x, kx, kk = pre
    e = 1.0 - c
    return (x[0] * c + kx[0] * s + kk[0] * e, x[1] * c + kx[1] * s + kk[1] * e, x[2] * c + kx[2] * s + kk[2] * e)


@njit(cache=True, inline="always", error_model="numpy")
def pose_rows(T):
    """The first three rows of a 4x4 pose as one 12-tuple (``[4 r + k]``: rotation ``k < 3``, translation ``k = 3``)."""
    return (T[0, 0], T[0, 1], T[0, 2], T[0, 3], T[1, 0], T[1, 1], T[1, 2], T[1, 3], T[2, 0], T[2, 1], T[2, 2], T[2, 3])


@njit(cache=True, inline="always", error_model="numpy")
def pose_inverse(T):
    """:func:`pose_rows` of ``T^-1`` for a rigid 4x4 ``T``."""
    t0 = -(T[0, 0] * T[0, 3] + T[1, 0] * T[1, 3] + T[2, 0] * T[2, 3])
    t1 = -(T[0, 1] * T[0, 3] + T[1, 1] * T[1, 3] + T[2, 1] * T[2, 3])
    t2 = -(T[0, 2] * T[0, 3] + T[1, 2] * T[1, 3] + T[2, 2] * T[2, 3])
    return (T[0, 0], T[1, 0], T[2, 0], t0, T[0, 1], T[1, 1], T[2, 1], t1, T[0, 2], T[1, 2], T[2, 2], t2)


@njit(cache=True, inline="always", error_model="numpy")
def rot_rows(pose, M):
    """The rows of ``R M^T`` for the rotation ``R`` of ``pose`` (:func:`pose_rows`) and ``M`` (9,), row-major."""
    return ((pose[0] * M[0] + pose[1] * M[1] + pose[2] * M[2], pose[0] * M[3] + pose[1] * M[4] + pose[2] * M[5],
             pose[0] * M[6] + pose[1] * M[7] + pose[2] * M[8]),
            (pose[4] * M[0] + pose[5] * M[1] + pose[6] * M[2], pose[4] * M[3] + pose[5] * M[4] + pose[6] * M[5],
             pose[4] * M[6] + pose[5] * M[7] + pose[6] * M[8]),
            (pose[8] * M[0] + pose[9] * M[1] + pose[10] * M[2], pose[8] * M[3] + pose[9] * M[4] + pose[10] * M[5],
             pose[8] * M[6] + pose[9] * M[7] + pose[10] * M[8]))


@njit(cache=True, inline="always", error_model="numpy")
def unit(y, x):
    """``(sin t, cos t)`` of ``t = atan2(y, x)``: ``(y, x) / hypot(y, x)``, ``(0, 1)`` at the origin."""
    r2 = x * x + y * y
    if not r2 > 0.0:
        return 0.0, 1.0
    ir = 1.0 / math.sqrt(r2)
    return y * ir, x * ir


@njit(cache=True, inline="always", error_model="numpy")
def sp1_args(p1, p2, k):
    """The ``atan2`` arguments ``(y, x)`` of ``t`` with ``R(k, t) p1 = p2``: ``t = atan2(k x p1 . p2,
    -(k x (k x p1)) . p2)`` (not normalised; the least-squares ``t`` when ``|p1| != |p2|``)."""
    kp = cross(k, p1)
    return dot(kp, p2), -dot(cross(k, kp), p2)


@njit(cache=True, inline="always", error_model="numpy")
def sp1_prep(p2, k):
    """The parts of :func:`sp1_args` that depend on ``p2`` and ``k`` alone: ``(k x p2, p2, k . p2)``."""
    return cross(k, p2), p2, dot(k, p2)


@njit(cache=True, inline="always", error_model="numpy")
def sp1_args_prep(p1, pre, k):
    """:func:`sp1_args` from :func:`sp1_prep`'s ``pre``: ``y = (k x p1) . p2 = -p1 . (k x p2)``,
    ``x = -(k x (k x p1)) . p2 = p1 . p2 - (k . p1)(k . p2)``."""
    kp2, p2, kd = pre
    return -dot(p1, kp2), dot(p1, p2) - dot(k, p1) * kd


@njit(cache=True, inline="always", error_model="numpy")
def sp1_cs(p1, p2, k):
    """``(sin t, cos t)`` of :func:`sp1_args`'s ``t``."""
    y, x = sp1_args(p1, p2, k)
    return unit(y, x)


@njit(cache=True, inline="always", error_model="numpy")
def sp4_prep(h, p, k):
    """The parts of :func:`sp4_cs` (``h . R(k, t) p = d``) that do not depend on ``d``: ``(|a|, sin phi,
    cos phi, (h . k) (k . p))`` (``phi = atan2(a_s, a_c)``), for a kernel that solves it for many ``d``."""
    kp = cross(k, p)
    a_s = dot(h, kp)
    a_c = -dot(h, cross(k, kp))
    na = math.sqrt(a_s * a_s + a_c * a_c)
    inv = 1.0 / na if na > 1e-14 else 0.0
    return na, a_s * inv, a_c * inv, dot(h, k) * dot(k, p)


@njit(cache=True, inline="always", error_model="numpy")
def sp4_solve(pre, d, reach, double):
    """:func:`sp4_cs` from :func:`sp4_prep`'s ``pre``."""
    na, sp, cp, hkkp = pre
    if not na > 1e-14:
        return 0, 0.0, 1.0, 0.0, 1.0, 0.0
    r = (d - hkkp) / na
    if not abs(r) <= 1.0 + reach:
        return 0, 0.0, 1.0, 0.0, 1.0, 0.0
    sa2 = (1.0 - r) * (1.0 + r)
    if abs(r) >= 1.0 or sa2 < double * double:  # phi (r > 0) or phi + pi
        return (1, sp, cp, 0.0, 1.0, 0.0) if r > 0 else (1, -sp, -cp, 0.0, 1.0, 0.0)
    sa = math.sqrt(sa2)  # acos(r): cosine r, sine sa
    return 2, sp * r + cp * sa, cp * r - sp * sa, sp * r - cp * sa, cp * r + sp * sa, sa


@njit(cache=True, error_model="numpy")
def sp4_cs(h, p, k, d, reach, double):
    """:func:`.subproblems.sp4` (``h . R(k, t) p = d``) as sines and cosines:
    ``(n, sin t_a, cos t_a, sin t_b, cos t_b, sine)``; unlike it, two roots whose half-angle sine is
    under ``double`` (``TOL.double_root`` on an exact model, as the OPW and UR kernels; 0 on a
    snapped one, whose refinement needs two distinct starts, and in the spherical kernel) are one double root (``n = 1``): the
    split that rounding in a target makes (up to ~1e-8 rad), not two solutions."""
    return sp4_solve(sp4_prep(h, p, k), d, reach, double)


@njit(cache=True, inline="always", error_model="numpy")
def sp3_prep(p1, p2, k):
    """The parts of :func:`sp3_cs` (``|R(k, t) p1 - p2| = d``) that do not depend on ``d``:
    :func:`sp4_prep` and ``(|p1|^2 + |p2|^2) / 2``."""
    return sp4_prep(p2, p1, k), 0.5 * (dot(p1, p1) + dot(p2, p2))


@njit(cache=True, inline="always", error_model="numpy")
def sp3_solve(pre, d2, reach, double):
    """:func:`sp3_cs` from :func:`sp3_prep`'s ``pre`` and the squared distance ``d2 = d^2``."""
    return sp4_solve(pre[0], pre[1] - 0.5 * d2, reach, double)


@njit(cache=True, error_model="numpy")
def sp3_cs(p1, p2, k, d, reach, double):
    """:func:`.subproblems.sp3` (``|R(k, t) p1 - p2| = d``) as sines and cosines: the returns of :func:`sp4_cs`."""
    return sp3_solve(sp3_prep(p1, p2, k), d * d, reach, double)


@njit(cache=True, inline="always", error_model="numpy")
def sp2_prep(p1, k1, k2):
    """The part of :func:`sp2_cs` that does not depend on ``p2``: its subproblem 4's :func:`sp4_prep`."""
    return sp4_prep(k2, p1, k1)


@njit(cache=True, inline="always", error_model="numpy")
def sp2_solve(pre, p1, p2, k1, k2, reach, double):
    """:func:`sp2_cs` from :func:`sp2_prep`'s ``pre``."""
    n, sa, ca, sb, cb, sine = sp4_solve(pre, dot(k2, p2), reach, double)
    a = b = (0.0, 1.0, 0.0, 1.0)
    if n >= 1:
        s2, c2 = sp1_cs(p2, rot_cs(k1, ca, sa, p1), k2)
        a = (sa, ca, s2, c2)
    if n >= 2:
        s2, c2 = sp1_cs(p2, rot_cs(k1, cb, sb, p1), k2)
        b = (sb, cb, s2, c2)
    return n, sine, a, b


@njit(cache=True, error_model="numpy")
def sp2_cs(p1, p2, k1, k2, reach, double):
    """``(t1, t2)`` with ``R(k1, t1) p1 = R(k2, t2) p2``: ``t1`` by :func:`sp4_cs` (``k2 . R(k1, t1) p1 =
    k2 . p2``), then ``t2`` by :func:`sp1_cs`; returns ``(n, sine, a, b)``, ``a, b`` the ``(sin t1, cos t1,
    sin t2, cos t2)`` of the first and second solution (``b``: ``(0, 1, 0, 1)`` when ``n < 2``, ``a`` too
    when ``n = 0``; ``sine`` as in :func:`sp4_cs`). No array: a kernel reads them into its lanes;
    :func:`sp2_prep` / :func:`sp2_solve` for one ``p1`` and many ``p2``."""
    return sp2_solve(sp2_prep(p1, k1, k2), p1, p2, k1, k2, reach, double)


@njit(cache=True, error_model="numpy")
def _cone(p0, k, p, ps, k2):
    """IK-Geo's cone polynomials of one side of :func:`sp5_cs`: ``|A x + p_s - H k2|^2 = -H^2 + P(H) +- sqrt(R(H))``,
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
def sp5_cs(p0, p1, p2, p3, k1, k2, k3, out):
    """``(t1, t2, t3)`` with ``p0 + R(k1, t1) p1 = R(k2, t2) (p2 + R(k3, t3) p3)`` as
    ``(sin t1, cos t1, sin t2, cos t2, sin t3, cos t3)`` into ``out`` (4, 6); returns their number (at
    most 4). Needs ``k1``, ``k3`` not parallel to ``k2``. The two cones' heights along ``k2`` must agree,
    a quartic in that height (IK-Geo's derivation); ``t1``, ``t3``: the circle points of each real
    root's height (:func:`unit`), ``t2``: :func:`sp1_cs`."""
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
        out[n, 0], out[n, 1] = unit(c1[0], c1[1])
        out[n, 2], out[n, 3] = sp1_cs(v3, v1, k2)
        out[n, 4], out[n, 5] = unit(c3[0], c3[1])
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
def sp6_cs(h0, h1, h2, h3, k0, k1, p0, p1, p2, p3, d1, d2, out, wk):
    """``(t1, t2)`` with ``h0 . R(k0, t1) p0 + h1 . R(k1, t2) p1 = d1``,
    ``h2 . R(k0, t1) p2 + h3 . R(k1, t2) p3 = d2``, every vector a 3-tuple) with ``out[4 i: 4 i + 4]``
    := ``(sin t1, cos t1, sin t2, cos t2)`` of solution ``i`` (``out`` (16,), each pair normalised:
    :func:`unit`); ``wk`` (:data:`SP6_WORK`,) flat scratch, indexed without views (a ``reshape``
    costs about 18 ns in compiled code). Returns the number of solutions. Linear in
    ``x = (sin t1, cos t1, sin t2, cos t2)``: ``x = x_min + N xi`` over the 2-D null space, and the two
    unit circles are two conics in ``xi`` whose resultant is a quartic (IK-Geo's two-ellipse intersection)."""
    # A (2, 4) at wk[0:8] (row r at 4 r), b at wk[8:10]
    for i in range(4):
        hh = h0 if i == 0 else (h1 if i == 1 else (h2 if i == 2 else h3))
        pp = p0 if i == 0 else (p1 if i == 1 else (p2 if i == 2 else p3))
        kk = k0 if i % 2 == 0 else k1
        kp = cross(kk, pp)
        wk[2 * i] = dot(hh, kp)
        wk[2 * i + 1] = -dot(hh, cross(kk, kp))
        wk[8 + i // 2] = (d1 if i == 0 else (d2 if i == 2 else wk[8 + i // 2])) - dot(hh, kk) * dot(kk, pp)
    g00, g01, g11 = 0.0, 0.0, 0.0
    for j in range(4):
        g00 += wk[j] * wk[j]
        g01 += wk[j] * wk[4 + j]
        g11 += wk[4 + j] * wk[4 + j]
    det = g00 * g11 - g01 * g01
    if not abs(det) > 1e-20:
        return 0
    i00, i01, i11 = g11 / det, -g01 / det, g00 / det
    y0, y1 = i00 * wk[8] + i01 * wk[9], i01 * wk[8] + i11 * wk[9]
    # xm at wk[10:14]; the projector onto the null space, I - A^T G^-1 A, at wk[14:30] (row m at 14 + 4 m)
    for j in range(4):
        wk[10 + j] = wk[j] * y0 + wk[4 + j] * y1
        u0, u1 = i00 * wk[j] + i01 * wk[4 + j], i01 * wk[j] + i11 * wk[4 + j]
        for m in range(4):
            wk[14 + 4 * m + j] = (1.0 if m == j else 0.0) - (wk[m] * u0 + wk[4 + m] * u1)
    # the null space N (4, 2) at wk[30:38] (row m at 30 + 2 m)
    j0, best = 0, -1.0
    for j in range(4):
        r = 14 + 4 * j
        nj = wk[r] ** 2 + wk[r + 1] ** 2 + wk[r + 2] ** 2 + wk[r + 3] ** 2
        if nj > best:
            j0, best = j, nj
    sb = math.sqrt(best)
    for m in range(4):
        wk[30 + 2 * m] = wk[14 + 4 * j0 + m] / sb
    best = -1.0
    w0 = w1 = w2 = w3 = 0.0  # set at j = 0 (best starts below any norm)
    for j in range(4):
        r = 14 + 4 * j
        d = wk[r] * wk[30] + wk[r + 1] * wk[32] + wk[r + 2] * wk[34] + wk[r + 3] * wk[36]
        u0, u1, u2, u3 = wk[r] - d * wk[30], wk[r + 1] - d * wk[32], wk[r + 2] - d * wk[34], wk[r + 3] - d * wk[36]
        nu = u0 * u0 + u1 * u1 + u2 * u2 + u3 * u3
        if nu > best:
            best, w0, w1, w2, w3 = nu, u0, u1, u2, u3
    sb = math.sqrt(best)
    wk[31], wk[33], wk[35], wk[37] = w0 / sb, w1 / sb, w2 / sb, w3 / sb
    xm0, xm1, xm2, xm3 = wk[10], wk[11], wk[12], wk[13]
    n00, n01, n10, n11, n20, n21, n30, n31 = wk[30], wk[31], wk[32], wk[33], wk[34], wk[35], wk[36], wk[37]
    A1, B1, C1, D1, E1, F1 = _conic(xm0, xm1, n00, n01, n10, n11)
    A2, B2, C2, D2, E2, F2 = _conic(xm2, xm3, n20, n21, n30, n31)
    ac0, ac1, ac2 = C1 * F2 - C2 * F1, C1 * D2 - C2 * D1, C1 * A2 - C2 * A1
    ab0, ab1 = C1 * E2 - C2 * E1, C1 * B2 - C2 * B1
    k0_ = E1 * F2 - E2 * F1
    k1_ = E1 * D2 + B1 * F2 - (E2 * D1 + B2 * F1)
    k2_ = E1 * A2 + B1 * D2 - (E2 * A1 + B2 * D1)
    k3_ = B1 * A2 - B2 * A1
    R0 = ac0 * ac0 - ab0 * k0_
    R1 = 2.0 * ac0 * ac1 - (ab0 * k1_ + ab1 * k0_)
    R2 = ac1 * ac1 + 2.0 * ac0 * ac2 - (ab0 * k2_ + ab1 * k1_)
    R3 = 2.0 * ac1 * ac2 - (ab0 * k3_ + ab1 * k2_)
    R4 = ac2 * ac2 - ab1 * k3_
    roots = wk[46:50]
    nr = quartic_roots_into(R4, R3, R2, R1, R0, wk[50:54], roots)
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
        s1, c1 = xm0 + n00 * x + n01 * y, xm1 + n10 * x + n11 * y
        s2, c2 = xm2 + n20 * x + n21 * y, xm3 + n30 * x + n31 * y
        if not (abs(s1 * s1 + c1 * c1 - 1.0) < 1e-6 and abs(s2 * s2 + c2 * c2 - 1.0) < 1e-6):
            continue
        out[4 * n], out[4 * n + 1] = unit(s1, c1)
        out[4 * n + 2], out[4 * n + 3] = unit(s2, c2)
        n += 1
    return n
