"""Compiled kernels of the spherical-wrist family (:mod:`.spherical`): the subproblem chain pose
by pose in scalar code (:mod:`.subproblems_cs`), and its single-pose and batched entries.

* :func:`raw`: the 8 raw branches of one tip-link pose (base frame); on a reversed model of the
  inverted pose (read transposed in place), each branch's joints stored in reverse order;
* :func:`single`: one TCP target -> :func:`.kernels.post_single` (windings, limits, residuals
  by the robot's chain, labels);
* :func:`batch`: ``(N, 4, 4)`` TCP targets -> 8 slots each, ``valid`` = exists and reproduces the
  target by the robot's chain (:func:`.kernels.chain_residuals`).

:func:`raw` takes no trigonometric call on its way (as :mod:`.opw_kernel`): the subproblems' ``_cs``
variants (:mod:`.subproblems_cs`: ``(sin, cos)`` pairs; the arm's subproblems with the double-root rule of
the OPW, UR and parallel kernels on an exact model: roots closer than ``TOL.double_root`` are one) give each
arm angle ``q1, q2, q3`` as its cosine and sine (from their ``atan2`` arguments,
by angle addition where subproblem 4 adds ``acos``; mode 4, axes 2, 3 meeting: ``q1`` by subproblem 3, ``(q2, q3)``
by subproblem 2), the wrist rotation ``R36`` is composed from
those by :func:`.subproblems_cs.rot_cs`, ``q5`` comes as a cosine and sine too and ``q4, q6`` as
``atan2`` arguments (:func:`.subproblems_cs.sp1_args`); every angle is then read by one SIMD
``atan2`` over :data:`LANES` lanes (:func:`.kernels.atan2_lanes`). A free joint's cosine and sine
(the seed's, at a singularity) are :func:`.kernels.sincos`'s, its stored value the seed itself.
The wrist runs as loops without branches over the 4 arm positions (``q5``) and the 8 branches
(``q4, q6``), compiled to SIMD code; the rare cases (the seed's ``q1`` leaving the wrist no
solution, a singular wrist) are scalar passes after them.
No heap allocation outside mode 0's quartic: the lanes and marks are scratch on the stack
(:func:`.subproblems_cs.stack_scratch`), ``R06`` three row tuples, no ``reshape`` view (each costs
tens of ns); mode 0's subproblem 5 writes into ``Q``'s first rows before ``Q`` is filled.

Refinement: snapped models refine every raw branch on the exact chain (:func:`.kernels.refine_raw`,
the project's one Newton refiner) before the residual check; mode 0 (subproblem 5, a quartic)
refines those whose chain residual exceeds ``TOL.refine`` (:func:`.kernels.refine_needed`).

:func:`reverse_joints` serves the other subproblem kernels (:mod:`.parallel3_kernel`, :mod:`.parallel123_kernel`).
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from ...tolerances import TOL
from . import kernels as K
from .claims import CLAIMS, claimed_poses
from .subproblems_cs import (add, cross, dot, neg, pose_inverse, pose_rows, rot_cs, rot_rows, sp1_args, sp1_cs, sp2_cs, sp2_prep, sp2_solve,
                             sp3_cs, sp3_prep, sp3_solve, sp4_cs, sp4_prep, sp4_solve, sp5_cs, stack_scratch, sub, vec)

__all__ = ["LAYOUT", "constants", "raw", "single", "batch", "reverse_joints",
           "CLAIMS"]

LAYOUT = K.COMMON.extend("spherical", mode=(), H=(6, 3), p01=3, p12=3, p23=3, p34=3, p6T=3, RM=(3, 3), d2=(), reversed=())
_L = LAYOUT.at
_P01, _P12, _P23, _P34, _P6T = _L.p01.start, _L.p12.start, _L.p23.start, _L.p34.start, _L.p6T.start


def constants(fields: dict, layout=LAYOUT) -> np.ndarray:
    """A constants vector for :func:`raw` alone from the family's ``fields``
    (:func:`.spherical.kernel_fields`) and the tolerances; the robot-chain fields of
    :data:`.kernels.COMMON` left zero: the numpy-side inverse's."""
    c = np.zeros(layout.size)
    values = {**fields, **TOL.fields()}
    for name, where in layout.at._asdict().items():
        if name in values:
            c[where] = np.asarray(values[name], dtype=float).ravel() if not isinstance(where, int) else values[name]
    return c


@njit(cache=True, inline="always", error_model="numpy")
def _rowsT(r0, r1, r2, x):
    """``R^T x`` for ``R`` of rows ``r0, r1, r2``."""
    return (r0[0] * x[0] + r1[0] * x[1] + r2[0] * x[2], r0[1] * x[0] + r1[1] * x[1] + r2[1] * x[2],
            r0[2] * x[0] + r1[2] * x[1] + r2[2] * x[2])


@njit(cache=True, error_model="numpy")
def reverse_joints(Q):
    """Each row of ``Q`` (8, 6) in reverse joint order, in place (a reversed chain's solution)."""
    for i in range(Q.shape[0]):
        for j in range(3):
            Q[i, j], Q[i, 5 - j] = Q[i, 5 - j], Q[i, j]


#: Lanes of :func:`raw`'s one :func:`~kr16kin.ik.chain_kernels.atan2_lanes` call: ``q1, q2, q3`` of arm
#: position ``k`` (4) in lanes ``4 j + k`` (their normalised sines and cosines, which the wrist reads
#: too); ``q4, q5, q6`` of branch ``i = 2 k + e`` (8) in lanes ``12 + 8 j + 4 e + k``: each angle's
#: lanes contiguous over the positions, so that the wrist's loops over them compile to SIMD code.
LANES = 36
#: Floats of :func:`raw`'s scratch: the lanes (``Y``, ``X``, ``atan2``); per position the min sine,
#: found, ``q1`` free, and the wrist's ``q5`` count, sine, ``R36 h6`` and ``R36^T h4`` (by component);
#: per branch wrist singular and ``|h4 x R(h5, q5) h6|^2``.
_WORK = 3 * LANES + 12 + 8 + 8 + 24 + 8


@njit(cache=True, inline="always", error_model="numpy")
def _put(Y, X, k, c1, s1, c2, s2, c3, s3):
    """Arm position ``k``'s cosines and sines of ``q1, q2, q3`` into its lanes."""
    X[k], Y[k], X[4 + k], Y[4 + k], X[8 + k], Y[8 + k] = c1, s1, c2, s2, c3, s3


@njit(cache=True, error_model="numpy")
def _nearest_wrist_q1(u, g6, m1, h4, h5, h6, c0, s0, reach):
    """Mode 3, wrist centre on axis 1 (``q1`` free, but the wrist reaches only the orientations with
    ``h4 . R36 h6`` in ``h4 . R(h5, q5) h6``'s range): ``(cos, sin)`` of the ``q1`` nearest ``(c0, s0)``
    (the seed's) at either end of that range (``u . R(-h1, q1) g6`` equal to it, :func:`sp4_cs`); the
    seed itself when none exists."""
    kp = cross(h5, h6)
    mid = dot(h4, h5) * dot(h5, h6)
    amp = math.sqrt(dot(h4, kp) ** 2 + dot(h4, cross(h5, kp)) ** 2)
    best, bc, bs = -2.0, c0, s0
    for end in range(2):
        n, sa, ca, sb, cb, _ = sp4_cs(u, g6, m1, mid + amp if end == 0 else mid - amp, reach, 0.0)
        for j in range(n):
            cj, sj = (ca, sa) if j == 0 else (cb, sb)
            if cj * c0 + sj * s0 > best:  # cos(q1 - seed)
                best, bc, bs = cj * c0 + sj * s0, cj, sj
    return bc, bs


@njit(cache=True, error_model="numpy")
def raw(c, T, q1_free, q4_free, Q, valid, sing):  # noqa: C901 - one straight-line derivation
    """The 8 raw branches of one tip-link pose ``T`` (4x4, base frame) into ``Q`` (8, 6) (module
    docstring); on a reversed model the pose is inverted first and each branch's joints reversed after."""
    H = c[_L.H]
    h1, h2, h3, h4, h5, h6 = vec(H, 0), vec(H, 3), vec(H, 6), vec(H, 9), vec(H, 12), vec(H, 15)
    m1, m2, m3 = neg(h1), neg(h2), neg(h3)
    p01, p12, p23, p34, p6T = vec(c, _P01), vec(c, _P12), vec(c, _P23), vec(c, _P34), vec(c, _P6T)
    reach, singular, exact = c[_L.tol_reach], c[_L.tol_singular], c[_L.tol_exact]
    double = c[_L.tol_double_root] * (1.0 - c[_L.refined])  # the arm's double roots (a snapped model: kept apart)
    mode = int(c[_L.mode])
    rev = c[_L.reversed] != 0.0
    pose = pose_inverse(T) if rev else pose_rows(T)
    r0, r1, r2 = rot_rows(pose, c[_L.RM])  # the rows of R06 = R_T RM^T (the inverse pose's on a reversed model)
    wk = stack_scratch(_WORK)  # the lanes, the marks (on the stack: no allocation)
    Y, X, A = wk[0:36], wk[36:72], wk[72:108]
    psine, have, free1 = wk[108:112], wk[112:116], wk[116:120]  # per position: min sine, found, q1 free
    wsing = wk[120:128]  # per branch: wrist singular (q4 free)
    N5, E5, Z6, Z4, KX = wk[128:132], wk[132:136], wk[136:148], wk[148:160], wk[160:168]
    w = (dot(r0, p6T), dot(r1, p6T), dot(r2, p6T))
    p16 = (pose[3] - w[0] - p01[0], pose[7] - w[1] - p01[1], pose[11] - w[2] - p01[2])
    for L in range(LANES):  # lanes no branch fills hold atan2(0, 1)
        Y[L], X[L] = 0.0, 1.0
    for k in range(4):
        psine[k], have[k], free1[k] = 1.0, 0.0, 0.0
    for i in range(8):
        valid[i] = False
        sing[i] = False
    if mode == 0:
        n = sp5_cs(neg(p12), p16, p23, p34, m1, h2, h3, Q)  # Q's first 4 rows its scratch (Q is set below)
        for k in range(n):
            _put(Y, X, k, Q[k, 1], Q[k, 0], Q[k, 3], Q[k, 2], Q[k, 5], Q[k, 4])
            have[k] = 1.0
    elif mode == 1:  # axes 2, 3 parallel: the wrist centre's height along axis 2 fixes q1
        off2 = dot(cross(h1, p16), cross(h1, p16))  # the wrist centre's squared distance from axis 1
        if off2 < exact * exact:  # on axis 1 q1 moves neither it nor that height: q1 free, the seed's
            n1, e1 = (1 if abs(dot(h2, p16) - c[_L.d2]) < exact else 0), 0.0
            (sa, ca), sb, cb = K.sincos(q1_free), 0.0, 1.0
        else:
            n1, sa, ca, sb, cb, e1 = sp4_cs(h2, p16, m1, c[_L.d2], reach, double)
        elbow = sp3_prep((-p34[0], -p34[1], -p34[2]), p23, h3)  # the arm's: once a pose, not once a shoulder
        for a in range(n1):
            c1, s1 = (ca, sa) if a == 0 else (cb, sb)
            x = sub(rot_cs(m1, c1, s1, p16), p12)
            n3, va, ua, vb, ub, e3 = sp3_solve(elbow, dot(x, x), reach, double)
            for b in range(n3):
                c3, s3 = (ua, va) if b == 0 else (ub, vb)
                s2, c2 = sp1_cs(add(p23, rot_cs(h3, c3, s3, p34)), x, h2)
                k = 2 * a + b
                _put(Y, X, k, c1, s1, c2, s2, c3, s3)
                psine[k], have[k], free1[k] = min(e1, e3), 1.0, 1.0 if off2 < exact * exact else 0.0
    elif mode == 3:  # axes 1, 2 parallel: the wrist centre's height along them fixes q3
        n3, va, ua, vb, ub, e3 = sp4_cs(h1, p34, h3, dot(h1, sub(sub(p16, p12), p23)), reach, double)
        m12 = (-p12[0], -p12[1], -p12[2])
        off2 = dot(cross(h1, p16), cross(h1, p16))  # the wrist centre's squared distance from axis 1
        on_axis = off2 < exact * exact  # q1 free: the seed's
        fs, fc = K.sincos(q1_free) if on_axis else (0.0, 1.0)
        for a in range(n3):
            c3, s3 = (ua, va) if a == 0 else (ub, vb)
            y = add(p23, rot_cs(h3, c3, s3, p34))
            n2, ha, ga, hb, gb, e2 = sp3_solve(sp3_prep(y, m12, h2), dot(p16, p16), reach, double)
            for b in range(n2):
                c2, s2 = (ga, ha) if b == 0 else (gb, hb)
                s1, c1 = (fs, fc) if on_axis else sp1_cs(add(p12, rot_cs(h2, c2, s2, y)), p16, h1)
                k = 2 * a + b
                _put(Y, X, k, c1, s1, c2, s2, c3, s3)
                psine[k], have[k] = 0.0 if off2 < singular * singular else min(e3, e2), 1.0
                free1[k] = 1.0 if on_axis else 0.0
    elif mode == 4:  # axes 2, 3 meet in O (p23 = 0): the wrist centre's distance from O fixes q1
        off2 = dot(cross(h1, p16), cross(h1, p16))
        if off2 < exact * exact:  # on axis 1 that distance does not depend on q1: q1 free, the seed's
            n1, e1 = (1 if abs(math.sqrt(dot(sub(p12, p16), sub(p12, p16))) - math.sqrt(dot(p34, p34))) < exact
                      else 0), 0.0
            (sa, ca), sb, cb = K.sincos(q1_free), 0.0, 1.0
        else:
            n1, sa, ca, sb, cb, e1 = sp3_cs(p12, p16, h1, math.sqrt(dot(p34, p34)), reach, double)
        for a in range(n1):
            c1, s1 = (ca, sa) if a == 0 else (cb, sb)
            # R2 R3 p34 = R1^T p16 - p12, i.e. R(-h2, q2) x = R(h3, q3) p34
            n23, e23, ra, rb = sp2_cs(sub(rot_cs(m1, c1, s1, p16), p12), p34, m2, h3, reach, double)
            for b in range(n23):
                k = 2 * a + b
                s2, c2, s3, c3 = ra if b == 0 else rb
                _put(Y, X, k, c1, s1, c2, s2, c3, s3)
                psine[k], have[k], free1[k] = min(e1, e23), 1.0, 1.0 if off2 < exact * exact else 0.0
    else:  # axes 1, 2 intersecting: the wrist centre's distance from their point fixes q3
        n3, va, ua, vb, ub, e3 = sp3_solve(sp3_prep(p34, (-p23[0], -p23[1], -p23[2]), h3), dot(p16, p16), reach, double)
        shoulder = sp2_prep(p16, m1, h2)  # the arm's: once a pose, not once an elbow
        for b in range(n3):
            c3, s3 = (ua, va) if b == 0 else (ub, vb)
            n12, e12, ra, rb = sp2_solve(shoulder, p16, add(p23, rot_cs(h3, c3, s3, p34)), m1, h2, reach, double)
            for a in range(n12):
                k = 2 * b + a
                s1, c1, s2, c2 = ra if a == 0 else rb
                _put(Y, X, k, c1, s1, c2, s2, c3, s3)
                psine[k], have[k] = min(e3, e12), 1.0
    # the wrist: R36 = R3^T R2^T R1^T R06 (R(-h, q) = R(h, -q)), from the positions' cosines and sines;
    # loops without branches over the positions and the branches (SIMD code), the rare cases after
    m4, m5, m6 = neg(h4), neg(h5), neg(h6)
    g6 = (dot(r0, h6), dot(r1, h6), dot(r2, h6))  # R06 h6
    na, sp, cp, hkkp = sp4_prep(h4, h6, h5)  # q5: h4 . R(h5, q5) h6 = h4 . R36 h6 (sp4_solve's, branch-free)
    na_ok = na > 1e-14
    for k in range(4):  # positions without a solution hold (0, 1) lanes: harmless values, no solution
        c1, s1, c2, s2, c3, s3 = X[k], Y[k], X[4 + k], Y[4 + k], X[8 + k], Y[8 + k]
        u = rot_cs(h2, c2, s2, rot_cs(h3, c3, s3, h4))  # R2 R3 h4: h4 . R36 h6 = u . R1^T g6
        g1 = rot_cs(m1, c1, s1, g6)  # R1^T g6
        r = (dot(u, g1) - hkkp) / na
        rc = min(max(r, -1.0), 1.0)  # |r| in [1, 1 + reach]: the double root phi or phi + pi (sa = 0)
        sa = math.sqrt((1.0 - rc) * (1.0 + rc))  # acos(rc): cosine rc, sine sa
        two = abs(r) < 1.0
        N5[k] = (2.0 if two else 1.0) if (na_ok and abs(r) <= 1.0 + reach and have[k] != 0.0) else 0.0
        E5[k] = sa if two else 0.0
        Y[20 + k], X[20 + k] = sp * rc + cp * sa, cp * rc - sp * sa
        Y[24 + k], X[24 + k] = sp * rc - cp * sa, cp * rc + sp * sa
        z6 = rot_cs(m3, c3, s3, rot_cs(m2, c2, s2, g1))  # R36 h6
        z4 = _rowsT(r0, r1, r2, rot_cs(h1, c1, s1, u))  # R36^T h4
        Z6[k], Z6[4 + k], Z6[8 + k], Z4[k], Z4[4 + k], Z4[8 + k] = z6[0], z6[1], z6[2], z4[0], z4[1], z4[2]
    for k in range(4):
        if N5[k] == 0.0 and have[k] != 0.0 and free1[k] != 0.0:  # the seed's q1 leaves the wrist no solution:
            c2, s2, c3, s3 = X[4 + k], Y[4 + k], X[8 + k], Y[8 + k]  # the nearest q1 that does
            u = rot_cs(h2, c2, s2, rot_cs(h3, c3, s3, h4))
            c1, s1 = _nearest_wrist_q1(u, g6, m1, h4, h5, h6, X[k], Y[k], reach)
            X[k], Y[k], free1[k] = c1, s1, 0.0
            g1 = rot_cs(m1, c1, s1, g6)
            n5, Y[20 + k], X[20 + k], Y[24 + k], X[24 + k], E5[k] = sp4_solve((na, sp, cp, hkkp), dot(u, g1), reach, 0.0)
            N5[k] = float(n5)
            z6 = rot_cs(m3, c3, s3, rot_cs(m2, c2, s2, g1))
            z4 = _rowsT(r0, r1, r2, rot_cs(h1, c1, s1, u))
            Z6[k], Z6[4 + k], Z6[8 + k], Z4[k], Z4[4 + k], Z4[8 + k] = z6[0], z6[1], z6[2], z4[0], z4[1], z4[2]
    for e in range(2):  # q4 (R(h4, q4) R(h5, q5) h6 = R36 h6) and q6 (R(-h6, q6) R(-h5, q5) h4 = R36^T h4)
        for k in range(4):
            m = 4 * e + k
            cs5, sn5 = X[20 + m], Y[20 + m]
            r56 = rot_cs(h5, cs5, sn5, h6)
            kx = cross(h4, r56)
            KX[m] = dot(kx, kx)
            Y[12 + m], X[12 + m] = sp1_args(r56, (Z6[k], Z6[4 + k], Z6[8 + k]), h4)
            Y[28 + m], X[28 + m] = sp1_args(rot_cs(m5, cs5, sn5, h4), (Z4[k], Z4[4 + k], Z4[8 + k]), m6)
    for i in range(8):
        k, m = i >> 1, 4 * (i & 1) + (i >> 1)
        if not N5[k] > (i & 1):
            continue
        if KX[m] < (exact * 10.0) ** 2:  # wrist singular: q4 + q6 alone is fixed, q4 the seed's
            c1, s1, c2, s2, c3, s3 = X[k], Y[k], X[4 + k], Y[4 + k], X[8 + k], Y[8 + k]
            cs5, sn5 = X[20 + m], Y[20 + m]
            sn4, cs4 = K.sincos(q4_free)
            x = cross(h6, h4 if abs(dot(h6, h4)) < 0.9 else h5)
            y = rot_cs(m3, c3, s3, rot_cs(m2, c2, s2, rot_cs(m1, c1, s1, (dot(r0, x), dot(r1, x), dot(r2, x)))))  # R36 x
            Y[28 + m], X[28 + m] = sp1_args(x, rot_cs(m5, cs5, sn5, rot_cs(m4, cs4, sn4, y)), h6)
            wsing[i] = 1.0
        else:
            wsing[i] = 0.0
        valid[i] = True
        sing[i] = wsing[i] != 0.0 or min(psine[k], E5[k]) < singular
    K.atan2_lanes(Y, X, A, LANES)
    for i in range(8):
        if not valid[i]:
            for j in range(6):
                Q[i, j] = np.nan
            continue
        k, m = i >> 1, 12 + 4 * (i & 1) + (i >> 1)
        q1 = q1_free if free1[k] != 0.0 else A[k]
        q4 = q4_free if wsing[i] != 0.0 else A[m]
        if rev:
            Q[i, 5], Q[i, 4], Q[i, 3] = K.wrap(q1), K.wrap(A[4 + k]), K.wrap(A[8 + k])
            Q[i, 2], Q[i, 1], Q[i, 0] = K.wrap(q4), K.wrap(A[m + 8]), K.wrap(A[m + 16])
        else:
            Q[i, 0], Q[i, 1], Q[i, 2] = K.wrap(q1), K.wrap(A[4 + k]), K.wrap(A[8 + k])
            Q[i, 3], Q[i, 4], Q[i, 5] = K.wrap(q4), K.wrap(A[m + 8]), K.wrap(A[m + 16])


@njit(cache=True, error_model="numpy")
def single(c, target, q1_free, q4_free, limits, validate, out):
    """Every solution of one TCP ``target`` (4x4) into ``out``: the returns of :func:`.kernels.single_pose`."""
    return K.single_pose(raw, c[_L.mode] == 0.0, c, target, q1_free, q4_free, limits, validate, out)


@njit(cache=True, nogil=True, error_model="numpy")
def batch(c, targets, limits, Q, valid, inl, sing, pos, ori, claims, spins):
    """All 8 slots of each of ``targets`` (N, 4, 4) into ``Q`` (N, 8, 6), the masks and residuals (N, 8), for the
    rows this thread claims from ``claims`` (:func:`.claims.claimed_poses`: its returns)."""
    return claimed_poses(raw, c[_L.mode] == 0.0, c, targets, limits, Q, valid, inl, sing, pos, ori, claims, spins)
