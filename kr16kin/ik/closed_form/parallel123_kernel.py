"""Compiled kernels of the family "axes 1-3 parallel, axes 5, 6 meeting" (:mod:`.parallel123`): the
subproblem chain pose by pose in scalar code, and its single-pose and batched entries (as
:mod:`.spherical_kernel`: :func:`.kernels.single_pose` / :func:`.kernels.batch_poses` finish them).

:func:`raw` derives each branch with sines and cosines only (:mod:`.subproblems_cs`): subproblems
4 (``q4``, ``q6``) and 3 (``q2``) by the angle-sum formulas of ``atan2 +- acos``, subproblem 1
(``q5``, ``theta``, ``q1``) by its normalised atan2 arguments; every angle is read at the end by
one SIMD ``atan2`` over :data:`LANES` lanes (:func:`.kernels.atan2_lanes`): no ``sin``, ``cos`` or
scalar ``atan2`` call (the seed of a free ``q6`` aside), one scratch allocation, no ``reshape``
view. A pair of roots closer than ``TOL.double_root`` is one double root (exact models, as the
OPW and UR kernels). ``singular``: a free axis 5 or 6, or a double root (the half-angle sine of
subproblem 4's or 3's pair under ``TOL.singular``).

No quartic: subproblems 4, 1 and 3 only, so only snapped models are refined (every branch, on
the exact chain) before the residual check by the robot's chain."""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from . import kernels as K
from .claims import CLAIMS, claimed_poses
from .spherical_kernel import reverse_joints
from .subproblems_cs import (add, cross, dot, neg, pose_inverse, pose_rows, rot_apply, rot_cs, rot_prep, rot_rows, sp1_args_prep,
                            sp1_cs, sp1_prep, sp3_prep, sp3_solve, sp4_cs, sub, vec)

__all__ = ["LAYOUT", "raw", "single", "batch", "CLAIMS"]

LAYOUT = K.COMMON.extend("parallel123", H=(6, 3), O=(6, 3), w=3, wT=3, RM=(3, 3), s2=(), s3=(), reversed=())
_L = LAYOUT.at


#: Lanes of :func:`_raw`'s one :func:`~kr16kin.ik.chain_kernels.atan2_lanes` call: per pair ``(a, b)``
#: of a ``q4`` and a ``q6`` root, ``8 (2 a + b) +`` 0 ``q6``, 1 ``q5``, 2 ``theta``, 3 ``q4``, then per
#: elbow ``e``, ``4 + 2 e`` ``q2`` (its paper angle) and ``5 + 2 e`` ``q1``.
LANES = 32


@njit(cache=True, error_model="numpy")
def raw(c, T, q1_free, q6_free, Q, valid, sing):
    """The 8 raw branches of one tip-link pose ``T`` (4x4, base frame) into ``Q`` (8, 6); on a
    reversed model the pose is inverted first and each branch's joints reversed after."""
    wk = np.empty(3 * LANES)  # the lanes (Y, X, atan2)
    if c[_L.reversed] != 0.0:
        _raw(c, pose_inverse(T), q6_free, Q, valid, sing, wk)
        reverse_joints(Q)
    else:
        _raw(c, pose_rows(T), q6_free, Q, valid, sing, wk)


@njit(cache=True, error_model="numpy")
def _raw(c, pose, q6_free, Q, valid, sing, wk):
    """:func:`raw` of a forward model: ``pose`` the rows of the tip pose (:func:`.subproblems_cs.pose_rows`),
    ``wk`` (``3 LANES``,) the lanes."""
    H, O = c[_L.H], c[_L.O]
    n, h4, h5, h6 = vec(H, 0), vec(H, 9), vec(H, 12), vec(H, 15)
    m4, m5, m6 = neg(h4), neg(h5), neg(h6)
    o1, o2, o3, o4 = vec(O, 0), vec(O, 3), vec(O, 6), vec(O, 9)
    w, wT = vec(c[_L.w], 0), vec(c[_L.wT], 0)
    reach, singular, exact = c[_L.tol_reach], c[_L.tol_singular], c[_L.tol_exact]
    double = c[_L.tol_double_root] * (1.0 - c[_L.refined])  # a snapped model: double roots kept apart
    s2, s3 = c[_L.s2], c[_L.s3]
    r0, r1, r2 = rot_rows(pose, c[_L.RM])  # the rows of R06 = R_T RM^T
    wt = (pose[3] + pose[0] * wT[0] + pose[1] * wT[1] + pose[2] * wT[2],
          pose[7] + pose[4] * wT[0] + pose[5] * wT[1] + pose[6] * wT[2],
          pose[11] + pose[8] * wT[0] + pose[9] * wT[1] + pose[10] * wT[2])
    v = (r0[0] * n[0] + r1[0] * n[1] + r2[0] * n[2], r0[1] * n[0] + r1[1] * n[1] + r2[1] * n[2],
         r0[2] * n[0] + r1[2] * n[1] + r2[2] * n[2])  # R06^T n
    for i in range(8):
        valid[i] = False
        sing[i] = False
        for j in range(6):
            Q[i, j] = np.nan
    p12, p23 = sub(o2, o1), sub(o3, o2)
    m12 = neg(p12)
    x = cross(n, h4)  # perpendicular to n (axis 4 is not parallel to it)
    ix = 1.0 / math.sqrt(dot(x, x))
    x = (x[0] * ix, x[1] * ix, x[2] * ix)
    w4o = sub(w, o4)
    vh6 = cross(v, h6)
    free6 = math.sqrt(dot(vh6, vh6)) < exact * 10.0  # axis 6 of the target along n: q6 keeps the seed
    sf6, cf6 = (math.sin(q6_free), math.cos(q6_free)) if free6 else (0.0, 1.0)
    Y, X, A = wk[0:LANES], wk[LANES:2 * LANES], wk[2 * LANES:3 * LANES]
    pre2, pre23 = sp3_prep(p23, m12, n), rot_prep(n, p23)  # subproblem 3 of q2, R(n, q2) p23: once per pose
    n4, s4a, c4a, s4b, c4b, dr4 = sp4_cs(n, w4o, h4, dot(n, sub(wt, o4)), reach, double)
    for j in range(16 * n4):
        Y[j], X[j] = 0.0, 1.0
    for a in range(n4):
        sn4, cs4 = (s4a, c4a) if a == 0 else (s4b, c4b)
        u = rot_cs(m4, cs4, sn4, n)  # R4^T n
        uh5 = cross(u, h5)
        free5 = math.sqrt(dot(uh5, uh5)) < exact * 10.0  # axis 5 along n: q5 and theta not separately fixed
        if free6:
            n6, s6a, c6a, s6b, c6b, dr6 = (1, sf6, cf6, 0.0, 1.0, 0.0) if abs(dot(h5, v) - dot(h5, u)) <= reach else (
                0, 0.0, 1.0, 0.0, 1.0, 0.0)
        else:
            n6, s6a, c6a, s6b, c6b, dr6 = sp4_cs(h5, v, h6, dot(h5, u), reach, double)
        w4 = add(o4, rot_cs(h4, cs4, sn4, w4o))
        x4 = rot_cs(m4, cs4, sn4, x)  # R4^T x
        for b in range(n6):
            sn6, cs6 = (s6a, c6a) if b == 0 else (s6b, c6b)
            L = 8 * (2 * a + b)
            Y[L], X[L], Y[L + 3], X[L + 3] = sn6, cs6, sn4, cs4
            y = rot_cs(h6, cs6, sn6, v)  # R6 v
            sn5, cs5 = (0.0, 1.0) if free5 else sp1_cs(y, u, h5)
            Y[L + 1], X[L + 1] = sn5, cs5
            zr = rot_cs(m6, cs6, sn6, rot_cs(m5, cs5, sn5, x4))
            z = (dot(r0, zr), dot(r1, zr), dot(r2, zr))  # R06 (R4 R5 R6)^T x
            snt, cst = sp1_cs(x, z, n)  # theta
            Y[L + 2], X[L + 2] = snt, cst
            d = sub(sub(wt, o1), rot_cs(n, cst, snt, sub(w4, o3)))
            n2, sa, ca, sb, cb, dr2 = sp3_solve(pre2, dot(d, d), reach, double)
            pre1 = sp1_prep(d, n)
            for e in range(n2):
                st2, ct2 = (sa, ca) if e == 0 else (sb, cb)
                Y[L + 4 + 2 * e], X[L + 4 + 2 * e] = st2, ct2
                Y[L + 5 + 2 * e], X[L + 5 + 2 * e] = sp1_args_prep(add(p12, rot_apply(pre23, ct2, st2)), pre1, n)
                i = 4 * a + 2 * b + e
                valid[i] = True
                sing[i] = (free5 or free6 or (dr4 if n4 == 2 else 0.0) < singular
                           or (dr6 if n6 == 2 else 0.0) < singular or (dr2 if n2 == 2 else 0.0) < singular)
    K.atan2_lanes(Y, X, A, 16 * n4)
    for i in range(8):
        if not valid[i]:
            continue
        L, e = 8 * (i // 2), i % 2
        q6 = q6_free if free6 else A[L]
        q5, theta, q4 = A[L + 1], A[L + 2], A[L + 3]
        t2, t1 = A[L + 4 + 2 * e], A[L + 5 + 2 * e]
        Q[i, 0], Q[i, 1], Q[i, 2] = K.wrap(t1), K.wrap(s2 * t2), K.wrap(s3 * (theta - t1 - t2))
        Q[i, 3], Q[i, 4], Q[i, 5] = K.wrap(q4), K.wrap(q5), K.wrap(q6)


@njit(cache=True, error_model="numpy")
def single(c, target, q1_free, qw_free, limits, validate, out):
    """Every solution of one TCP ``target`` (4x4) into ``out``: the returns of :func:`.kernels.single_pose`."""
    return K.single_pose(raw, False, c, target, q1_free, qw_free, limits, validate, out)


@njit(cache=True, nogil=True, error_model="numpy")
def batch(c, targets, limits, Q, valid, inl, sing, pos, ori, claims, spins):
    """All 8 slots of each of ``targets`` (N, 4, 4) into ``Q`` (N, 8, 6), the masks and residuals (N, 8), for the
    rows this thread claims from ``claims`` (:func:`.claims.claimed_poses`: its returns)."""
    return claimed_poses(raw, False, c, targets, limits, Q, valid, inl, sing, pos, ori, claims, spins)
