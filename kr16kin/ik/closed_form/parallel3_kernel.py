"""Compiled kernels of the three-parallel-axes family (:mod:`.parallel3`): the subproblem chain
pose by pose in scalar code, and its single-pose and batched entries (as :mod:`.spherical_kernel`:
:func:`.kernels.post_single` / :func:`.kernels.store_batch` finish them).

:func:`raw` derives each branch with sines and cosines only (:mod:`.subproblems_cs`): subproblem
6 gives ``(q1, q5)`` as the unit vectors ``(sin, cos)`` of its linear system, subproblems 1 and 3
give the atan2 arguments of ``theta14``, ``q6``, ``q3`` and ``q2`` (normalised where the next
rotation needs them), and every angle is read at the end by one SIMD ``atan2`` over :data:`LANES`
lanes (:func:`.kernels.atan2_lanes`): no ``sin``, ``cos`` or scalar ``atan2`` call (the seed of a
free ``q6`` aside), one scratch allocation, no ``reshape`` view (each costs about 18 ns). A pair
of subproblem-3 roots closer than ``TOL.double_root`` (sine of the half-angle) is one double root,
as in the OPW and UR kernels (on exact models; a snapped model keeps them apart for the refinement).

The quartic of subproblem 6 carries its conditioning, so every raw branch whose chain residual
exceeds ``TOL.refine`` is Newton-refined on the exact chain (:func:`.kernels.refine_needed`) before
the residual check, whose chain residuals the batch reuses."""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from . import kernels as K
from .claims import CLAIMS, claimed_poses
from .spherical_kernel import reverse_joints
from .subproblems import rot
from .subproblems_cs import (SP6_WORK, add, cross, dot, neg, pose_inverse, pose_rows, rot_apply, rot_cs, rot_prep, rot_rows, sp1_args,
                            sp1_args_prep, sp1_cs, sp1_prep, sp3_prep, sp3_solve, sp6_cs, sub, vec)

__all__ = ["LAYOUT", "raw", "single", "batch", "CLAIMS"]

LAYOUT = K.COMMON.extend("parallel3", H=(6, 3), P=(7, 3), RM=(3, 3), d1=(), s3=(), s4=(), reversed=())
_L = LAYOUT.at


#: Lanes of :func:`_raw`'s one :func:`~kr16kin.ik.chain_kernels.atan2_lanes` call: per
#: subproblem-6 solution ``k``, ``8 k +`` 0 ``q1``, 1 ``q5``, 2 ``theta14``, 3 ``q6``, then per elbow
#: ``e``, ``4 + 2 e`` ``q3`` (its paper angle) and ``5 + 2 e`` ``q2``.
LANES = 32

#: Floats of :func:`raw`'s one scratch array: subproblem 6's solutions (16) and scratch, the
#: free-``q6`` marks (4) and the lanes (``Y``, ``X``, ``atan2``).
_WORK = 16 + SP6_WORK + 4 + 3 * LANES


@njit(cache=True, error_model="numpy")
def raw(c, T, q1_free, q6_free, Q, valid, sing):
    """The 8 raw branches of one tip-link pose ``T`` (4x4, base frame) into ``Q`` (8, 6); on a
    reversed model the pose is inverted first and each branch's joints reversed after."""
    wk = np.empty(_WORK)
    if c[_L.reversed] != 0.0:
        _raw(c, pose_inverse(T), q6_free, Q, valid, sing, wk)
        reverse_joints(Q)
    else:
        _raw(c, pose_rows(T), q6_free, Q, valid, sing, wk)


@njit(cache=True, error_model="numpy")
def _raw(c, pose, q6_free, Q, valid, sing, wk):
    """:func:`raw` of a forward model: ``pose`` the rows of the tip pose (:func:`pose_rows`), ``wk``
    (:data:`_WORK`,) scratch."""
    H, P = c[_L.H], c[_L.P]
    h1, n, h5, h6 = vec(H, 0), vec(H, 3), vec(H, 12), vec(H, 15)
    m1, mn, m5, m6 = neg(h1), neg(n), neg(h5), neg(h6)
    p01, p12, p23, p34, p45, p56, p6T = vec(P, 0), vec(P, 3), vec(P, 6), vec(P, 9), vec(P, 12), vec(P, 15), vec(P, 18)
    reach, singular, exact = c[_L.tol_reach], c[_L.tol_singular], c[_L.tol_exact]
    double = c[_L.tol_double_root] * (1.0 - c[_L.refined])  # a snapped model: double roots kept apart
    s3, s4 = c[_L.s3], c[_L.s4]
    r0, r1, r2 = rot_rows(pose, c[_L.RM])  # the rows of R06 = R_T RM^T
    w = (dot(r0, p6T), dot(r1, p6T), dot(r2, p6T))
    p16 = (pose[3] - w[0] - p01[0], pose[7] - w[1] - p01[1], pose[11] - w[2] - p01[2])
    g6 = (dot(r0, h6), dot(r1, h6), dot(r2, h6))  # R06 h6
    g5 = (dot(r0, h5), dot(r1, h5), dot(r2, h5))  # R06 h5
    for i in range(8):
        valid[i] = False
        sing[i] = False
        for j in range(6):
            Q[i, j] = np.nan
    t15 = wk[0:16]  # (sin q1, cos q1, sin q5, cos q5) per solution
    n15 = sp6_cs(n, n, n, n, m1, h5, p16, neg(p56), g6, m6, c[_L.d1], 0.0, t15, wk[16:16 + SP6_WORK])
    free6 = wk[16 + SP6_WORK:20 + SP6_WORK]
    o = 20 + SP6_WORK
    Y, X, A = wk[o:o + LANES], wk[o + LANES:o + 2 * LANES], wk[o + 2 * LANES:o + 3 * LANES]
    for j in range(8 * n15):
        Y[j], X[j] = 0.0, 1.0
    pre3, pre34 = sp3_prep(neg(p34), p23, n), rot_prep(n, p34)  # subproblem 3 of q3, R(n, q3) p34: once per pose
    for k in range(n15):
        sn1, cs1, sn5, cs5 = t15[4 * k], t15[4 * k + 1], t15[4 * k + 2], t15[4 * k + 3]
        L = 8 * k
        Y[L], X[L], Y[L + 1], X[L + 1] = sn1, cs1, sn5, cs5
        a = rot_cs(h5, cs5, sn5, h6)
        ax = cross(n, a)
        wsine = math.sqrt(dot(ax, ax))
        wfree = wsine < exact * 10.0  # axis 6 along n: q6 keeps the seed, theta14 closes the rotation
        free6[k] = 1.0 if wfree else 0.0
        if wfree:
            x = cross(n, h1 if abs(dot(n, h1)) < 0.9 else h5)
            z = rot(m6, q6_free, rot_cs(m5, cs5, sn5, x))
            y = rot_cs(m1, cs1, sn1, (dot(r0, z), dot(r1, z), dot(r2, z)))  # R14 x
            sn14, cs14 = sp1_cs(x, y, n)
        else:
            sn14, cs14 = sp1_cs(a, rot_cs(m1, cs1, sn1, g6), n)  # R1^T R06 h6
            Y[L + 3], X[L + 3] = sp1_args(h5, rot_cs(m5, cs5, sn5, rot_cs(mn, cs14, sn14, rot_cs(m1, cs1, sn1, g5))), h6)
        Y[L + 2], X[L + 2] = sn14, cs14
        d_in = sub(sub(rot_cs(m1, cs1, sn1, p16), p12), rot_cs(n, cs14, sn14, add(rot_cs(h5, cs5, sn5, p56), p45)))
        n3, sa, ca, sb, cb, s3n = sp3_solve(pre3, dot(d_in, d_in), reach, double)
        pre1 = sp1_prep(d_in, n)
        for e in range(n3):
            st3, ct3 = (sa, ca) if e == 0 else (sb, cb)
            y = rot_apply(pre34, ct3, st3)  # R(n, q3) p34
            Y[L + 4 + 2 * e], X[L + 4 + 2 * e] = st3, ct3
            Y[L + 5 + 2 * e], X[L + 5 + 2 * e] = sp1_args_prep((p23[0] + y[0], p23[1] + y[1], p23[2] + y[2]), pre1, n)
            i = 2 * k + e
            valid[i] = True
            sing[i] = wsine < singular or (s3n if n3 == 2 else 0.0) < singular
    K.atan2_lanes(Y, X, A, 8 * n15)
    for i in range(2 * n15):
        if not valid[i]:
            continue
        k, e = i // 2, i % 2
        L = 8 * k
        q1, q5, t14 = A[L], A[L + 1], A[L + 2]
        q6 = q6_free if free6[k] != 0.0 else A[L + 3]
        t3, t2 = A[L + 4 + 2 * e], A[L + 5 + 2 * e]
        Q[i, 0], Q[i, 1], Q[i, 2] = K.wrap(q1), K.wrap(t2), K.wrap(s3 * t3)
        Q[i, 3], Q[i, 4], Q[i, 5] = K.wrap(s4 * (t14 - t2 - t3)), K.wrap(q5), K.wrap(q6)


@njit(cache=True, error_model="numpy")
def single(c, target, q1_free, qw_free, limits, validate, out):
    """Every solution of one TCP ``target`` (4x4) into ``out``: the returns of :func:`.kernels.single_pose`."""
    return K.single_pose(raw, True, c, target, q1_free, qw_free, limits, validate, out)


@njit(cache=True, nogil=True, error_model="numpy")
def batch(c, targets, limits, Q, valid, inl, sing, pos, ori, claims, spins):
    """All 8 slots of each of ``targets`` (N, 4, 4) into ``Q`` (N, 8, 6), the masks and residuals (N, 8), for the
    rows this thread claims from ``claims`` (:func:`.claims.claimed_poses`: its returns)."""
    return claimed_poses(raw, True, c, targets, limits, Q, valid, inl, sing, pos, ori, claims, spins)
