"""Paden-Kahan subproblems 1-6 returning angles, compiled scalar code over 3-tuples (Elias and Wen,
IK-Geo, 2022). Subproblems 5 and 6 are the ``atan2`` of their sine-cosine variants' pairs in
:mod:`.subproblems_cs`, where the kernels' variants of all of them live, with the 3-vector helpers
(re-exported here); subproblems 1-4 read their angles by their own ``atan2`` / ``acos``.

Every vector is a tuple ``(x, y, z)``, every axis ``k`` a unit vector, ``R(k, t)`` the rotation by
``t`` about ``k``:

* :func:`sp1` ``R(k, t) p1 = p2``: ``t = atan2(k x p1 . p2, -(k x (k x p1)) . p2)`` (one solution;
  the least-squares one when ``|p1| != |p2|``);
* :func:`sp4` ``h . R(k, t) p = d``: ``a_s sin t + a_c cos t = b``, ``t = atan2(a_s, a_c) +- acos(b / |a|)``
  (0, 1 (double root) or 2 solutions);
* :func:`sp3` ``|R(k, t) p1 - p2| = d``: :func:`sp4` with ``h = p2``, ``d' = (|p1|^2 + |p2|^2 - d^2) / 2``;
* :func:`sp2` ``R(k1, t1) p1 = R(k2, t2) p2``: ``t1`` by :func:`sp4` (``k2 . R(k1, t1) p1 = k2 . p2``),
  then ``t2`` by :func:`sp1`;
* :func:`sp5` ``p0 + R(k1, t1) p1 = R(k2, t2) (p2 + R(k3, t3) p3)``: :func:`.subproblems_cs.sp5_cs`'s
  angles, up to 4;
* :func:`sp6` two equations ``h . R(k1, t1) p + h' . R(k2, t2) p' = d`` in the same two angles:
  :func:`.subproblems_cs.sp6_cs`'s angles, up to 4.

The quartic of subproblems 5 and 6 is :func:`.quartic.quartic_roots_into`.

Reachability: a ratio ``|b / |a||`` up to ``1 + reach`` counts as a double root (``reach`` is
``TOL.reach``, passed in); beyond, no solution. Degenerate data (``|a| = 0``: the subproblem
has a continuum of solutions or none) returns no solution, never NaN arithmetic.
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from .quartic import quartic_roots
from .subproblems_cs import SP6_WORK, add, cross, dot, rot_cs, scale, sp5_cs, sp6_cs, sub

__all__ = ["dot", "cross", "sub", "add", "scale", "rot", "rot_cs", "sp1", "sp2", "sp3", "sp4", "sp5", "sp6", "quartic_roots"]


@njit(cache=True, error_model="numpy")
def rot(k, t, x):
    """``R(k, t) x`` (Rodrigues)."""
    return rot_cs(k, math.cos(t), math.sin(t), x)


@njit(cache=True, error_model="numpy")
def sp1(p1, p2, k):
    """``t`` with ``R(k, t) p1 = p2`` (least squares when the two are not on one circle)."""
    kp = cross(k, p1)
    return math.atan2(dot(kp, p2), -dot(cross(k, kp), p2))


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
def sp3(p1, p2, k, d, reach):
    """``t`` with ``|R(k, t) p1 - p2| = d``: the returns of :func:`sp4`."""
    return sp4(p2, p1, k, 0.5 * (dot(p1, p1) + dot(p2, p2) - d * d), reach)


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
def sp5(p0, p1, p2, p3, k1, k2, k3, out):
    """``(t1, t2, t3)`` with ``p0 + R(k1, t1) p1 = R(k2, t2) (p2 + R(k3, t3) p3)`` into ``out``
    (4, 3); returns their number (at most 4). Needs ``k1``, ``k3`` not parallel to ``k2``.
    The angles of :func:`.subproblems_cs.sp5_cs`'s sines and cosines."""
    cs = np.empty((4, 6))
    n = sp5_cs(p0, p1, p2, p3, k1, k2, k3, cs)
    for i in range(n):
        for j in range(3):
            out[i, j] = math.atan2(cs[i, 2 * j], cs[i, 2 * j + 1])
    return n


@njit(cache=True, error_model="numpy")
def sp6(h, k, p, d1, d2, out):
    """``(t1, t2)`` with ``h0 . R(k0, t1) p0 + h1 . R(k1, t2) p1 = d1`` and
    ``h2 . R(k0, t1) p2 + h3 . R(k1, t2) p3 = d2`` (``h``, ``p`` (4, 3), ``k`` (2, 3) arrays) into
    ``out`` (4, 2); returns their number. The angles of :func:`.subproblems_cs.sp6_cs`'s sines and cosines."""
    cs = np.empty(16 + SP6_WORK)
    n = sp6_cs((h[0, 0], h[0, 1], h[0, 2]), (h[1, 0], h[1, 1], h[1, 2]), (h[2, 0], h[2, 1], h[2, 2]),
               (h[3, 0], h[3, 1], h[3, 2]), (k[0, 0], k[0, 1], k[0, 2]), (k[1, 0], k[1, 1], k[1, 2]),
               (p[0, 0], p[0, 1], p[0, 2]), (p[1, 0], p[1, 1], p[1, 2]), (p[2, 0], p[2, 1], p[2, 2]),
               (p[3, 0], p[3, 1], p[3, 2]), d1, d2, cs[0:16], cs[16:])
    for i in range(n):
        out[i, 0] = math.atan2(cs[4 * i], cs[4 * i + 1])
        out[i, 1] = math.atan2(cs[4 * i + 2], cs[4 * i + 3])
    return n
