"""Compiled kernels of the spherical-wrist family (:mod:`.spherical`): the subproblem chain pose
by pose in scalar code (:mod:`.subproblems`), and its single-pose and batched entries.

* :func:`raw`: the 8 raw branches of one tip-link pose (base frame);
* :func:`single`: one TCP target -> :func:`.kernels.post_single` (windings, limits, residuals
  by the robot's chain, labels);
* :func:`batch`: ``(N, 4, 4)`` TCP targets -> 8 slots each, ``valid`` = exists and reproduces the
  target by the robot's chain (:func:`.kernels.chain_residuals`).

Refinement: snapped models refine every raw branch on the exact chain (:func:`.kernels.refine_raw`,
the project's one Newton refiner) before the residual check; mode 0 (subproblem 5, a quartic)
refines those whose chain residual exceeds ``TOL.refine`` (:func:`.kernels.refine_needed`).
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from ...tolerances import TOL
from . import kernels as K
from .subproblems import add, cross, dot, rot, rot_cs, sp1, sp2, sp3, sp4, sp5, sub

__all__ = ["LAYOUT", "constants", "raw", "single", "batch", "invert_rigid", "mat_vec", "on_chain", "reverse_joints"]

LAYOUT = K.COMMON.extend("spherical", mode=(), H=(6, 3), p01=3, p12=3, p23=3, p34=3, p6T=3, RM=(3, 3), d2=(), reversed=())
_L = LAYOUT.at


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


@njit(cache=True, error_model="numpy")
def _v(c, where):
    a = c[where]
    return (a[0], a[1], a[2])


@njit(cache=True, error_model="numpy")
def mat_vec(R, x):
    """``R @ x`` for a 3x3 ``R`` and a 3-tuple ``x`` (a 3-tuple)."""
    return (R[0, 0] * x[0] + R[0, 1] * x[1] + R[0, 2] * x[2], R[1, 0] * x[0] + R[1, 1] * x[1] + R[1, 2] * x[2],
            R[2, 0] * x[0] + R[2, 1] * x[1] + R[2, 2] * x[2])


@njit(cache=True, error_model="numpy")
def _matT(R, x):
    return (R[0, 0] * x[0] + R[1, 0] * x[1] + R[2, 0] * x[2], R[0, 1] * x[0] + R[1, 1] * x[1] + R[2, 1] * x[2],
            R[0, 2] * x[0] + R[1, 2] * x[1] + R[2, 2] * x[2])


@njit(cache=True, inline="always", error_model="numpy")
def on_chain(raw_forward, reversed_chain, c, T, free_a, free_b, Q, valid, sing):
    """``raw_forward(c, T, free_a, free_b, Q, valid, sing)``, a family's 8 raw branches of the tip
    pose ``T``; on a model solved on the reversed chain (``reversed_chain``) of the inverted pose,
    each branch's joints reversed after."""
    if not reversed_chain:
        raw_forward(c, T, free_a, free_b, Q, valid, sing)
        return
    Ti = np.empty((4, 4))
    invert_rigid(T, Ti)
    raw_forward(c, Ti, free_a, free_b, Q, valid, sing)
    reverse_joints(Q)


@njit(cache=True, error_model="numpy")
def raw(c, T, q1_free, q4_free, Q, valid, sing):
    """The 8 raw branches of one tip-link pose ``T`` (4x4, base frame) into ``Q`` (8, 6); on a
    reversed model the pose is inverted first and each branch's joints reversed after."""
    on_chain(_raw, c[_L.reversed] != 0.0, c, T, q1_free, q4_free, Q, valid, sing)


@njit(cache=True, error_model="numpy")
def invert_rigid(T, out):
    """``out`` := ``T^-1`` for a rigid transform ``T`` (4x4)."""
    for r in range(3):
        for k in range(3):
            out[r, k] = T[k, r]
    for r in range(3):
        out[r, 3] = -(T[0, r] * T[0, 3] + T[1, r] * T[1, 3] + T[2, r] * T[2, 3])
    out[3, 0] = out[3, 1] = out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True, error_model="numpy")
def reverse_joints(Q):
    """Each row of ``Q`` (8, 6) in reverse joint order, in place (a reversed chain's solution)."""
    for i in range(Q.shape[0]):
        for j in range(3):
            Q[i, j], Q[i, 5 - j] = Q[i, 5 - j], Q[i, j]


@njit(cache=True, error_model="numpy")
def _raw(c, T, q1_free, q4_free, Q, valid, sing):  # noqa: C901 - one straight-line derivation
    """:func:`raw` of a (forward) spherical-wrist model."""
    Hm = c[_L.H].reshape(6, 3)
    h1, h2, h3 = (Hm[0, 0], Hm[0, 1], Hm[0, 2]), (Hm[1, 0], Hm[1, 1], Hm[1, 2]), (Hm[2, 0], Hm[2, 1], Hm[2, 2])
    h4, h5, h6 = (Hm[3, 0], Hm[3, 1], Hm[3, 2]), (Hm[4, 0], Hm[4, 1], Hm[4, 2]), (Hm[5, 0], Hm[5, 1], Hm[5, 2])
    m1, m2, m3 = (-h1[0], -h1[1], -h1[2]), (-h2[0], -h2[1], -h2[2]), (-h3[0], -h3[1], -h3[2])
    p01, p12, p23, p34, p6T = _v(c, _L.p01), _v(c, _L.p12), _v(c, _L.p23), _v(c, _L.p34), _v(c, _L.p6T)
    RM = c[_L.RM].reshape(3, 3)
    reach, singular, exact = c[_L.tol_reach], c[_L.tol_singular], c[_L.tol_exact]
    mode = int(c[_L.mode])
    wk = np.empty(45)  # one allocation: R06, the positions (q1, q2, q3), their sines, found, two scratch
    R06 = wk[0:9].reshape(3, 3)  # R_T RM^T
    for r in range(3):
        for k in range(3):
            R06[r, k] = T[r, 0] * RM[k, 0] + T[r, 1] * RM[k, 1] + T[r, 2] * RM[k, 2]
    w = mat_vec(R06, p6T)
    p16 = (T[0, 3] - w[0] - p01[0], T[1, 3] - w[1] - p01[1], T[2, 3] - w[2] - p01[2])
    pos = wk[9:21].reshape(4, 3)
    psine = wk[21:25]
    have = wk[25:29]  # 1.0: position k found
    for k in range(4):
        psine[k], have[k] = 1.0, 0.0
    for i in range(8):
        valid[i] = False
        sing[i] = False
        for j in range(6):
            Q[i, j] = np.nan
    if mode == 0:
        tmp = wk[29:41].reshape(4, 3)
        n = sp5((-p12[0], -p12[1], -p12[2]), p16, p23, p34, m1, h2, h3, tmp)
        for k in range(n):
            pos[k] = tmp[k]
            have[k] = 1.0
    elif mode == 1:
        n1, ta, tb, s1 = sp4(h2, p16, m1, c[_L.d2], reach)
        for a in range(n1):
            q1 = ta if a == 0 else tb
            x = sub(rot(m1, q1, p16), p12)
            n3, ua, ub, s3 = sp3((-p34[0], -p34[1], -p34[2]), p23, h3, math.sqrt(dot(x, x)), reach)
            for b in range(n3):
                q3 = ua if b == 0 else ub
                y = rot(h3, q3, p34)
                k = 2 * a + b
                pos[k, 0], pos[k, 1], pos[k, 2] = q1, sp1((p23[0] + y[0], p23[1] + y[1], p23[2] + y[2]), x, h2), q3
                psine[k] = min(s1, s3)
                have[k] = 1.0
    elif mode == 3:  # axes 1, 2 parallel: the wrist centre's height along them fixes q3
        n3, ua, ub, s3 = sp4(h1, p34, h3, dot(h1, sub(sub(p16, p12), p23)), reach)
        m12 = (-p12[0], -p12[1], -p12[2])
        for a in range(n3):
            q3 = ua if a == 0 else ub
            y = add(p23, rot(h3, q3, p34))
            n2, va, vb, s2 = sp3(y, m12, h2, math.sqrt(dot(p16, p16)), reach)
            for b in range(n2):
                q2 = va if b == 0 else vb
                k = 2 * a + b
                pos[k, 0], pos[k, 1], pos[k, 2] = sp1(add(p12, rot(h2, q2, y)), p16, h1), q2, q3
                psine[k] = min(s3 if n3 == 2 else 0.0, s2 if n2 == 2 else 0.0)
                have[k] = 1.0
    else:
        n3, ua, ub, s3 = sp3(p34, (-p23[0], -p23[1], -p23[2]), h3, math.sqrt(dot(p16, p16)), reach)
        t12 = wk[41:45].reshape(2, 2)
        for b in range(n3):
            q3 = ua if b == 0 else ub
            y = rot(h3, q3, p34)
            n12, s12 = sp2(p16, (p23[0] + y[0], p23[1] + y[1], p23[2] + y[2]), m1, h2, reach, t12)
            for a in range(n12):
                k = 2 * b + a
                pos[k, 0], pos[k, 1], pos[k, 2] = t12[a, 0], t12[a, 1], q3
                psine[k] = min(s3, s12)
                have[k] = 1.0
    # the wrist: R36 = R3^T R2^T R1^T R06
    m4, m5, m6 = (-h4[0], -h4[1], -h4[2]), (-h5[0], -h5[1], -h5[2]), (-h6[0], -h6[1], -h6[2])
    for k in range(4):
        if have[k] == 0.0:
            continue
        q1, q2, q3 = pos[k, 0], pos[k, 1], pos[k, 2]
        s1, c1 = math.sin(q1), math.cos(q1)  # each joint's cosine and sine once (R(-h, q) = R(h, -q))
        s2, c2 = math.sin(q2), math.cos(q2)
        s3, c3 = math.sin(q3), math.cos(q3)
        z6 = rot_cs(m3, c3, s3, rot_cs(m2, c2, s2, rot_cs(m1, c1, s1, mat_vec(R06, h6))))  # R36 h6
        z4 = _matT(R06, rot_cs(h1, c1, s1, rot_cs(h2, c2, s2, rot_cs(h3, c3, s3, h4))))  # R36^T h4
        n5, ta, tb, s5 = sp4(h4, h6, h5, dot(h4, z6), reach)
        for e in range(n5):
            q5 = ta if e == 0 else tb
            sn5, cs5 = math.sin(q5), math.cos(q5)
            r56 = rot_cs(h5, cs5, sn5, h6)
            kx = cross(h4, r56)
            if math.sqrt(dot(kx, kx)) < exact * 10.0:  # wrist singular: q4 + q6 alone is fixed
                q4 = q4_free
                x = cross(h6, h4 if abs(dot(h6, h4)) < 0.9 else h5)
                y = rot_cs(m3, c3, s3, rot_cs(m2, c2, s2, rot_cs(m1, c1, s1, mat_vec(R06, x))))  # R36 x
                q6 = sp1(x, rot_cs(m5, cs5, sn5, rot(m4, q4, y)), h6)
                wsing = True
            else:
                q4 = sp1(r56, z6, h4)
                q6 = sp1(rot_cs(m5, cs5, sn5, h4), z4, m6)
                wsing = False
            i = 2 * k + e
            valid[i] = True
            sing[i] = wsing or min(psine[k], s5 if n5 == 2 else 0.0) < singular
            Q[i, 0], Q[i, 1], Q[i, 2] = K.wrap(q1), K.wrap(q2), K.wrap(q3)
            Q[i, 3], Q[i, 4], Q[i, 5] = K.wrap(q4), K.wrap(q5), K.wrap(q6)


@njit(cache=True, error_model="numpy")
def single(c, target, q1_free, q4_free, limits, validate, out):
    """Every solution of one TCP ``target`` (4x4) into ``out``: the returns of :func:`.kernels.single_pose`."""
    return K.single_pose(raw, c[_L.mode] == 0.0, c, target, q1_free, q4_free, limits, validate, out)


@njit(cache=True, nogil=True, error_model="numpy")
def batch(c, targets, limits, Q, valid, inl, sing, pos, ori):
    """All 8 slots of each of ``targets`` (N, 4, 4) into ``Q`` (N, 8, 6), the masks and residuals (N, 8)."""
    K.batch_poses(raw, c[_L.mode] == 0.0, c, targets, limits, Q, valid, inl, sing, pos, ori)
