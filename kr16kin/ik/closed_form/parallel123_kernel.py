"""Compiled kernels of the family "axes 1-3 parallel, axes 5, 6 meeting" (:mod:`.parallel123`): the
subproblem chain pose by pose in scalar code, and its single-pose and batched entries (as
:mod:`.spherical_kernel`: :func:`.kernels.single_pose` / :func:`.kernels.batch_poses` finish them).
No quartic: subproblems 4, 1 and 3 only, so only snapped models are refined (every branch, on
the exact chain) before the residual check by the robot's chain."""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from . import kernels as K
from .spherical_kernel import mat_vec, on_chain
from .subproblems import add, cross, dot, rot, rot_cs, sp1, sp3, sp4, sub

__all__ = ["LAYOUT", "raw", "single", "batch"]

LAYOUT = K.COMMON.extend("parallel123", H=(6, 3), O=(6, 3), w=3, wT=3, RM=(3, 3), s2=(), s3=(), reversed=())
_L = LAYOUT.at


@njit(cache=True, error_model="numpy")
def raw(c, T, q1_free, q6_free, Q, valid, sing):
    """The 8 raw branches of one tip-link pose ``T`` (4x4, base frame) into ``Q`` (8, 6); on a
    reversed model the pose is inverted first and each branch's joints reversed after."""
    on_chain(_raw, c[_L.reversed] != 0.0, c, T, q1_free, q6_free, Q, valid, sing)


@njit(cache=True, error_model="numpy")
def _row(M, i):
    return (M[i, 0], M[i, 1], M[i, 2])


@njit(cache=True, error_model="numpy")
def _raw(c, T, q1_free, q6_free, Q, valid, sing):  # q1_free unused: A1 is never free here
    Hm = c[_L.H].reshape(6, 3)
    Om = c[_L.O].reshape(6, 3)
    n, h4, h5, h6 = _row(Hm, 0), _row(Hm, 3), _row(Hm, 4), _row(Hm, 5)
    m4, m5, m6 = (-h4[0], -h4[1], -h4[2]), (-h5[0], -h5[1], -h5[2]), (-h6[0], -h6[1], -h6[2])
    o1, o2, o3, o4 = _row(Om, 0), _row(Om, 1), _row(Om, 2), _row(Om, 3)
    wv, wT = c[_L.w], c[_L.wT]
    w = (wv[0], wv[1], wv[2])
    RM = c[_L.RM].reshape(3, 3)
    reach, singular, exact = c[_L.tol_reach], c[_L.tol_singular], c[_L.tol_exact]
    s2, s3 = c[_L.s2], c[_L.s3]
    R06 = np.empty((3, 3))
    for r in range(3):
        for k in range(3):
            R06[r, k] = T[r, 0] * RM[k, 0] + T[r, 1] * RM[k, 1] + T[r, 2] * RM[k, 2]
    wt = (T[0, 3] + T[0, 0] * wT[0] + T[0, 1] * wT[1] + T[0, 2] * wT[2],
          T[1, 3] + T[1, 0] * wT[0] + T[1, 1] * wT[1] + T[1, 2] * wT[2],
          T[2, 3] + T[2, 0] * wT[0] + T[2, 1] * wT[1] + T[2, 2] * wT[2])
    v = (R06[0, 0] * n[0] + R06[1, 0] * n[1] + R06[2, 0] * n[2], R06[0, 1] * n[0] + R06[1, 1] * n[1] + R06[2, 1] * n[2],
         R06[0, 2] * n[0] + R06[1, 2] * n[1] + R06[2, 2] * n[2])  # R06^T n
    for i in range(8):
        valid[i] = False
        sing[i] = False
        for j in range(6):
            Q[i, j] = np.nan
    p12, p23 = sub(o2, o1), sub(o3, o2)
    m12 = (-p12[0], -p12[1], -p12[2])
    x = cross(n, h4)  # perpendicular to n (axis 4 is not parallel to it)
    x = (x[0] / math.sqrt(dot(x, x)), x[1] / math.sqrt(dot(x, x)), x[2] / math.sqrt(dot(x, x)))
    w4o = sub(w, o4)
    vh6 = cross(v, h6)
    free6 = math.sqrt(dot(vh6, vh6)) < exact * 10.0  # axis 6 of the target along n: q6 keeps the seed
    n4, ta, tb, sn4 = sp4(n, w4o, h4, dot(n, sub(wt, o4)), reach)
    for a in range(n4):
        q4 = ta if a == 0 else tb
        sn4, cs4 = math.sin(q4), math.cos(q4)  # its cosine and sine once (R(-h, q) = R(h, -q))
        u = rot_cs(m4, cs4, sn4, n)  # R4^T n
        uh5 = cross(u, h5)
        free5 = math.sqrt(dot(uh5, uh5)) < exact * 10.0  # axis 5 along n: q5 and theta not separately fixed
        if free6:
            n6, t6a, t6b, sn6 = (1, q6_free, 0.0, 0.0) if abs(dot(h5, v) - dot(h5, u)) <= reach else (0, 0.0, 0.0, 0.0)
        else:
            n6, t6a, t6b, sn6 = sp4(h5, v, h6, dot(h5, u), reach)
        w4 = add(o4, rot_cs(h4, cs4, sn4, w4o))
        for b in range(n6):
            q6 = t6a if b == 0 else t6b
            sn6, cs6 = math.sin(q6), math.cos(q6)
            y = rot_cs(h6, cs6, sn6, v)  # R6 v
            q5 = 0.0 if free5 else sp1(y, u, h5)
            z = mat_vec(R06, rot_cs(m6, cs6, sn6, rot(m5, q5, rot_cs(m4, cs4, sn4, x))))  # R06 (R4 R5 R6)^T x
            theta = sp1(x, z, n)
            d = sub(sub(wt, o1), rot(n, theta, sub(w4, o3)))
            n2, ua, ub, sn2 = sp3(p23, m12, n, math.sqrt(dot(d, d)), reach)
            for e in range(n2):
                t2 = ua if e == 0 else ub
                t1 = sp1(add(p12, rot(n, t2, p23)), d, n)
                t3 = theta - t1 - t2
                i = 4 * a + 2 * b + e
                valid[i] = True
                sing[i] = (free5 or free6 or (sn4 if n4 == 2 else 0.0) < singular
                           or (sn6 if n6 == 2 else 0.0) < singular or (sn2 if n2 == 2 else 0.0) < singular)
                Q[i, 0], Q[i, 1], Q[i, 2] = K.wrap(t1), K.wrap(s2 * t2), K.wrap(s3 * t3)
                Q[i, 3], Q[i, 4], Q[i, 5] = K.wrap(q4), K.wrap(q5), K.wrap(q6)


@njit(cache=True, error_model="numpy")
def single(c, target, q1_free, qw_free, limits, validate, out):
    """Every solution of one TCP ``target`` (4x4) into ``out``: the returns of :func:`.kernels.single_pose`."""
    return K.single_pose(raw, False, c, target, q1_free, qw_free, limits, validate, out)


@njit(cache=True, nogil=True, error_model="numpy")
def batch(c, targets, limits, Q, valid, inl, sing, pos, ori):
    """All 8 slots of each of ``targets`` (N, 4, 4) into ``Q`` (N, 8, 6), the masks and residuals (N, 8)."""
    K.batch_poses(raw, False, c, targets, limits, Q, valid, inl, sing, pos, ori)
