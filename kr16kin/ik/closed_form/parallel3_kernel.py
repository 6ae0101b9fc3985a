"""Compiled kernels of the three-parallel-axes family (:mod:`.parallel3`): the subproblem chain
pose by pose in scalar code, and its single-pose and batched entries (as :mod:`.spherical_kernel`:
:func:`.kernels.post_single` / :func:`.kernels.store_batch` finish them). The quartic of
subproblem 6 carries its conditioning, so every raw branch whose chain residual exceeds
``TOL.refine`` is Newton-refined on the exact chain (:func:`.kernels.refine_needed`) before the
residual check, whose chain residuals the batch reuses."""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from . import kernels as K
from .spherical_kernel import mat_vec, on_chain
from .subproblems import cross, dot, rot, rot_cs, sp1, sp3, sp6, sub

__all__ = ["LAYOUT", "raw", "single", "batch"]

LAYOUT = K.COMMON.extend("parallel3", H=(6, 3), P=(7, 3), RM=(3, 3), d1=(), s3=(), s4=(), reversed=())
_L = LAYOUT.at


@njit(cache=True, error_model="numpy")
def raw(c, T, q1_free, q6_free, Q, valid, sing):
    """The 8 raw branches of one tip-link pose ``T`` (4x4, base frame) into ``Q`` (8, 6); on a
    reversed model the pose is inverted first and each branch's joints reversed after."""
    on_chain(_raw, c[_L.reversed] != 0.0, c, T, q1_free, q6_free, Q, valid, sing)


@njit(cache=True, error_model="numpy")
def _raw(c, T, q1_free, q6_free, Q, valid, sing):  # q1_free unused: A1 is never free here
    Hm = c[_L.H].reshape(6, 3)
    Pm = c[_L.P].reshape(7, 3)
    h1, n = (Hm[0, 0], Hm[0, 1], Hm[0, 2]), (Hm[1, 0], Hm[1, 1], Hm[1, 2])
    h5, h6 = (Hm[4, 0], Hm[4, 1], Hm[4, 2]), (Hm[5, 0], Hm[5, 1], Hm[5, 2])
    m1, mn, m5, m6 = (-h1[0], -h1[1], -h1[2]), (-n[0], -n[1], -n[2]), (-h5[0], -h5[1], -h5[2]), (-h6[0], -h6[1], -h6[2])
    p01, p12, p23 = (Pm[0, 0], Pm[0, 1], Pm[0, 2]), (Pm[1, 0], Pm[1, 1], Pm[1, 2]), (Pm[2, 0], Pm[2, 1], Pm[2, 2])
    p34, p45, p56 = (Pm[3, 0], Pm[3, 1], Pm[3, 2]), (Pm[4, 0], Pm[4, 1], Pm[4, 2]), (Pm[5, 0], Pm[5, 1], Pm[5, 2])
    p6T = (Pm[6, 0], Pm[6, 1], Pm[6, 2])
    RM = c[_L.RM].reshape(3, 3)
    reach, singular, exact = c[_L.tol_reach], c[_L.tol_singular], c[_L.tol_exact]
    s3, s4 = c[_L.s3], c[_L.s4]
    wk = np.empty(47)  # one allocation: R06, subproblem 6's data (Hs, Ks, Ps) and roots
    R06 = wk[0:9].reshape(3, 3)
    for r in range(3):
        for k in range(3):
            R06[r, k] = T[r, 0] * RM[k, 0] + T[r, 1] * RM[k, 1] + T[r, 2] * RM[k, 2]
    w = mat_vec(R06, p6T)
    p16 = (T[0, 3] - w[0] - p01[0], T[1, 3] - w[1] - p01[1], T[2, 3] - w[2] - p01[2])
    g6 = mat_vec(R06, (h6[0], h6[1], h6[2]))  # R06 h6
    g5 = mat_vec(R06, (h5[0], h5[1], h5[2]))  # R06 h5
    for i in range(8):
        valid[i] = False
        sing[i] = False
        for j in range(6):
            Q[i, j] = np.nan
    Hs = wk[9:21].reshape(4, 3)
    Ks = wk[21:27].reshape(2, 3)
    Ps = wk[27:39].reshape(4, 3)
    for i in range(4):
        for j in range(3):
            Hs[i, j] = n[j]
    for j in range(3):
        Ks[0, j], Ks[1, j] = m1[j], h5[j]
        Ps[0, j], Ps[1, j], Ps[2, j], Ps[3, j] = p16[j], -p56[j], g6[j], -h6[j]
    t15 = wk[39:47].reshape(4, 2)
    n15 = sp6(Hs, Ks, Ps, c[_L.d1], 0.0, t15)
    for k in range(n15):
        q1, q5 = t15[k, 0], t15[k, 1]
        sn1, cs1 = math.sin(q1), math.cos(q1)  # each angle's cosine and sine once (R(-h, q) = R(h, -q))
        sn5, cs5 = math.sin(q5), math.cos(q5)
        a = rot_cs(h5, cs5, sn5, h6)
        ax = cross(n, a)
        wsine = math.sqrt(dot(ax, ax))
        b1 = rot_cs(m1, cs1, sn1, g6)  # R1^T R06 h6
        if wsine < exact * 10.0:  # axis 6 along n: q6 keeps the seed, theta14 closes the rotation
            q6 = q6_free
            x = cross(n, h1 if abs(dot(n, h1)) < 0.9 else h5)
            y = rot_cs(m1, cs1, sn1, mat_vec(R06, rot(m6, q6, rot_cs(m5, cs5, sn5, x))))  # R14 x
            t14 = sp1(x, y, n)
        else:
            t14 = sp1(a, b1, n)
            q6 = 0.0
        sn14, cs14 = math.sin(t14), math.cos(t14)
        d_in = sub(sub(sub(rot_cs(m1, cs1, sn1, p16), p12), rot_cs(n, cs14, sn14, rot_cs(h5, cs5, sn5, p56))),
                   rot_cs(n, cs14, sn14, p45))
        n3, ua, ub, s3n = sp3((-p34[0], -p34[1], -p34[2]), p23, n, math.sqrt(dot(d_in, d_in)), reach)
        if not wsine < exact * 10.0:
            q6 = sp1(h5, rot_cs(m5, cs5, sn5, rot_cs(mn, cs14, sn14, rot_cs(m1, cs1, sn1, g5))), h6)
        for e in range(n3):
            t3 = ua if e == 0 else ub
            y = rot(n, t3, p34)
            t2 = sp1((p23[0] + y[0], p23[1] + y[1], p23[2] + y[2]), d_in, n)
            t4 = t14 - t2 - t3
            i = 2 * k + e
            valid[i] = True
            sing[i] = wsine < singular or (s3n if n3 == 2 else 0.0) < singular
            Q[i, 0], Q[i, 1], Q[i, 2] = K.wrap(q1), K.wrap(t2), K.wrap(s3 * t3)
            Q[i, 3], Q[i, 4], Q[i, 5] = K.wrap(s4 * t4), K.wrap(q5), K.wrap(q6)


@njit(cache=True, error_model="numpy")
def single(c, target, q1_free, qw_free, limits, validate, out):
    """Every solution of one TCP ``target`` (4x4) into ``out``: the returns of :func:`.kernels.single_pose`."""
    return K.single_pose(raw, True, c, target, q1_free, qw_free, limits, validate, out)


@njit(cache=True, nogil=True, error_model="numpy")
def batch(c, targets, limits, Q, valid, inl, sing, pos, ori):
    """All 8 slots of each of ``targets`` (N, 4, 4) into ``Q`` (N, 8, 6), the masks and residuals (N, 8)."""
    K.batch_poses(raw, True, c, targets, limits, Q, valid, inl, sing, pos, ori)
