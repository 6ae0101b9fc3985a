"""Compiled kernels of the OPW family: the inverse of :func:`kr16kin.ik.closed_form.opw.inverse`
pose by pose in scalar code, and its single-pose and batched entries.

* :func:`_raw` (called by every entry): the 8 raw branches of one family-frame pose (the
  numpy reference's formulas, with the sines and cosines of A1 and of the elbow angle taken
  algebraically), every angle of them read by one SIMD ``atan2`` over :data:`LANES` lanes;
* :func:`single`: one TCP target -> :func:`kernels.post_single <.kernels.post_single>`'s
  every in-limit solution, residuals by the robot's chain, labels;
* :func:`batch`: ``(N, 4, 4)`` TCP targets -> 8 slots each, with ``valid`` meaning "exists
  and reproduces the target": each slot's residuals measured by :func:`residuals`, the OPW
  model's own forward kinematics evaluated at the slot's joint values (fresh sines and
  cosines), which check 8 of :mod:`.detect` proved equal to the robot's FK to
  ``TOL.family_fk`` at load. Where the stored joint values are the derived angles up to
  whole turns (every slot not clipped onto a limit), the model is evaluated with the cosines
  and sines the derivation found for them (no new trigonometry, and one SIMD loop over the 4
  arm branches: what keeps the residual within the batch's time); a slot clipped onto a limit
  is evaluated afresh;
* :func:`single_snapped`, :func:`batch_snapped`: the same for a snapped family, every branch
  refined and measured on the robot's chain (kernels of their own: an exact family's compile no
  Newton refinement).

Constants: one vector of layout :data:`LAYOUT` (:data:`.kernels.COMMON` plus the OPW lengths
``a1, a2, b, c1, c2, c3, c4``, the joint offsets, the sign corrections, and ``elbow``:
``k = hypot(a2, c3)``, ``psi3 = atan2(a2, c3)``, its cosine and sine, ``1 / (2 c2 k)``).
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from . import kernels as K

__all__ = ["LAYOUT", "LANES", "single", "single_snapped", "batch", "batch_snapped", "residuals"]

LAYOUT = K.COMMON.extend("opw", opw=7, offsets=6, signs=6, elbow=5)
_L = LAYOUT.at


#: Rows of :func:`_raw`'s ``trig`` (one column per arm branch): cosine and sine of t1, t2,
#: t2 + t3, t4, t5, t6.
TRIG = 12


@njit(cache=True, inline="always", error_model="numpy")
def _store_trig(trig, a, th4, ct1, st1, ca2, sa2, cp, sp, s5, M22, M02, M12, M00, M01, M10, M11, wsing):
    """``trig[:, a]`` of :func:`_raw`: arm branch ``a``'s cosines and sines, the wrist's from the
    rotation ``M`` they were read from (atan2's arguments, normalised by the identities of a
    rotation's entries). The flipped wrist ``(t4 + pi, -t5, t6 + pi)`` negates ``c4, s4, s5, c6,
    s6``, which the products of :func:`_trig_residuals` cancel exactly: one column serves both."""
    c5, sn5 = M22, s5  # s5^2 + M22^2 = 1: a column of the rotation M
    if wsing:
        sn4, c4 = K.sincos(th4)
        c5, sn5 = (1.0, 0.0) if M22 >= 0 else (-1.0, 0.0)
    else:
        c4, sn4 = M02 / s5, M12 / s5
    if M22 >= 0:  # t6 = sigma - t4; |(M00 + M11, M10 - M01)| = 1 + M22
        r = 1.0 / (1.0 + M22)
        x, y = (M00 + M11) * r, (M10 - M01) * r
        c6, sn6 = x * c4 + y * sn4, y * c4 - x * sn4
    else:  # t6 = t4 - delta; |(M00 - M11, M10 + M01)| = 1 - M22
        r = 1.0 / (1.0 - M22)
        x, y = -(M00 - M11) * r, -(M10 + M01) * r
        c6, sn6 = c4 * x + sn4 * y, sn4 * x - c4 * y
    trig[0, a], trig[1, a], trig[2, a], trig[3, a], trig[4, a], trig[5, a] = ct1, st1, ca2, sa2, cp, sp
    trig[6, a], trig[7, a], trig[8, a], trig[9, a], trig[10, a], trig[11, a] = c4, sn4, c5, sn5, c6, sn6


#: Angles :func:`_raw` reads with one :func:`~kr16kin.ik.chain_kernels.atan2_lanes` call: per
#: shoulder ``s``, ``t1`` (lane ``s``) and the elbow angle (``2 + s``); per arm branch
#: ``b = 2 s + e``, ``t2`` (``4 + b``), ``t5`` (``8 + b``), ``t4`` (``12 + b``) and the wrist's sum
#: or difference angle (``16 + b``).
LANES = 20


@njit(cache=True, error_model="numpy")
def _raw(c, T, q1_free, q4_free, Q, valid, sing, trig, want_trig, lanes, wsing):
    """The 8 raw branches of one end-frame pose ``T`` (4x4, family frame) into ``Q`` (8, 6), robot
    convention (``valid``: exists, ``sing``: flagged singular); with ``want_trig``, also
    ``trig[:, a]`` (``(TRIG, 4)``) := the cosines and sines the derivation of arm branch ``a``
    (raw branches ``2 a`` and ``2 a + 1``) found for its paper angles ``t1, t2, t2 + t3, t4, t5,
    t6`` (:data:`TRIG`), from which :func:`_trig_residuals` recomposes its pose without new sines.

    Two passes: the first derives every branch's cosines and sines and the arguments of the
    angles read from them (``lanes[0]``, ``lanes[1]``: y, x of :data:`LANES`); one SIMD
    ``atan2`` over the lanes (``lanes[2]``); the second assembles the joint values.
    ``wsing`` (4,) bool: scratch (the wrist singularity of each arm branch)."""
    p, off, sg = c[_L.opw], c[_L.offsets], c[_L.signs]
    exact, reach, singular = c[_L.tol_exact], c[_L.tol_reach], c[_L.tol_singular]
    dmax = 1.0 - c[_L.tol_snap_seed] * c[_L.refined]  # a snapped model: double roots kept apart
    a1, b, c1, c2, c4 = p[0], p[2], p[3], p[4], p[6]
    th4_free = q4_free * sg[3] - off[3]  # t4 at a wrist singularity
    Cx = T[0, 3] - c4 * T[0, 2]
    Cy = T[1, 3] - c4 * T[1, 2]
    Cz = T[2, 3] - c4 * T[2, 2]
    rho2 = Cx * Cx + Cy * Cy
    rho = math.sqrt(rho2)
    m2 = rho2 - b * b
    if 0.0 > m2 >= -2.0 * abs(b) * reach:  # rounding at the shoulder singularity (rho = |b|): reachable
        m2 = 0.0
    m = math.sqrt(m2) if m2 > 0.0 else 0.0
    on_axis = rho < exact
    direct1 = on_axis or m2 < 0.0  # t1 by subtracting angles (lanes 0, 1 then hold its sine and cosine)
    el = c[_L.elbow]
    k, psi3, cpsi, spsi, inv2ck = el[0], el[1], el[2], el[3], el[4]
    nz = Cz - c1
    Y, X, A = lanes[0], lanes[1], lanes[2]
    for s in range(2):
        cx1 = m if s == 0 else -m
        if direct1:
            th1 = (q1_free * sg[0] - off[0] if on_axis else math.atan2(Cy, Cx)) - math.atan2(b, cx1)
            st1, ct1 = K.sincos(th1)
            A[s] = th1  # kept over the atan2 pass: lane s is restored from here
        else:  # th1 = atan2(Cy, Cx) - atan2(b, cx1), by angle subtraction (hypot(b, cx1) = rho)
            ct1, st1 = (Cx * cx1 + Cy * b) / rho2, (Cy * cx1 - Cx * b) / rho2
        Y[s], X[s] = st1, ct1
        # rows of Rz(th1)^T R: u (x), v (y); R's third row is T[2, :3]
        u0 = ct1 * T[0, 0] + st1 * T[1, 0]
        u1 = ct1 * T[0, 1] + st1 * T[1, 1]
        u2 = ct1 * T[0, 2] + st1 * T[1, 2]
        v0 = -st1 * T[0, 0] + ct1 * T[1, 0]
        v1 = -st1 * T[0, 1] + ct1 * T[1, 1]
        v2 = -st1 * T[0, 2] + ct1 * T[1, 2]
        nx = cx1 - a1
        D = (nx * nx + nz * nz - c2 * c2 - k * k) * inv2ck
        ok = abs(D) <= 1.0 + reach and m2 >= 0.0
        D = min(dmax, max(-dmax, D))
        sacos = math.sqrt((1.0 - D) * (1.0 + D))  # 1 - D is exact near the stretched arm (D close to 1)
        if sacos < c[_L.tol_double_root]:  # stretched or folded: one solution, in both elbow slots
            D, sacos = (1.0 if D > 0.0 else -1.0), 0.0
        Y[2 + s], X[2 + s] = sacos, D  # the elbow angle acos(D)
        r = math.sqrt(nx * nx + nz * nz)
        cB, sB = (nz / r, nx / r) if r > 0.0 else (1.0, 0.0)  # cos/sin(base2)
        for e in range(2):
            sb = sacos if e == 0 else -sacos
            gx, gy = c2 + k * D, k * sb
            # th2 = atan2(nx, nz) - atan2(gy, gx) and phi = th2 + th3, by angle addition
            rg = math.sqrt(gx * gx + gy * gy)
            cg, sgm = (gx / rg, gy / rg) if rg > 0.0 else (1.0, 0.0)
            ca2, sa2 = cB * cg + sB * sgm, sB * cg - cB * sgm  # cos/sin(th2)
            ca, sa = ca2 * D - sa2 * sb, sa2 * D + ca2 * sb
            cp, sp = ca * cpsi + sa * spsi, sa * cpsi - ca * spsi
            M00 = cp * u0 - sp * T[2, 0]
            M01 = cp * u1 - sp * T[2, 1]
            M02 = cp * u2 - sp * T[2, 2]
            M22 = sp * u2 + cp * T[2, 2]
            M10, M11, M12 = v0, v1, v2
            s5 = math.sqrt(M02 * M02 + M12 * M12)
            a = 2 * s + e
            Y[4 + a], X[4 + a] = sa2, ca2
            Y[8 + a], X[8 + a] = s5, M22
            Y[12 + a], X[12 + a] = M12, M02
            if M22 >= 0:  # t6 = atan2(M10 - M01, M00 + M11) - t4
                Y[16 + a], X[16 + a] = M10 - M01, M00 + M11
            else:  # t6 = t4 - atan2(-(M10 + M01), -(M00 - M11))
                Y[16 + a], X[16 + a] = -(M10 + M01), -(M00 - M11)
            ws = s5 < exact
            wsing[a] = ws
            flag = ok and (s5 < singular or abs(sb) < singular or m < singular)
            i = 4 * s + 2 * e
            valid[i] = valid[i + 1] = ok
            sing[i] = sing[i + 1] = flag
            if want_trig:  # every arm branch (finite values; a branch that does not exist is never read)
                _store_trig(trig, a, th4_free, ct1, st1, ca2, sa2, cp, sp, s5, M22, M02, M12, M00, M01, M10, M11, ws)
    if direct1:
        d0, d1 = A[0], A[1]
    K.atan2_lanes(Y, X, A, LANES)
    if direct1:
        A[0], A[1] = d0, d1
    for s in range(2):
        th1 = A[s]
        for e in range(2):
            i = 4 * s + 2 * e
            if not valid[i]:
                for j in range(6):
                    Q[i, j] = Q[i + 1, j] = np.nan
                continue
            a = 2 * s + e
            th3 = (A[2 + s] if e == 0 else -A[2 + s]) - psi3
            th2, th5, th4, g6 = A[4 + a], A[8 + a], A[12 + a], A[16 + a]
            if wsing[a]:
                th4 = th4_free
                th5 = 0.0 if X[8 + a] >= 0 else math.pi
            th6 = g6 - th4 if X[8 + a] >= 0 else th4 - g6
            Q[i, 0] = Q[i + 1, 0] = K.wrap((th1 + off[0]) * sg[0])
            Q[i, 1] = Q[i + 1, 1] = K.wrap((th2 + off[1]) * sg[1])
            Q[i, 2] = Q[i + 1, 2] = K.wrap((th3 + off[2]) * sg[2])
            Q[i, 3] = K.wrap((th4 + off[3]) * sg[3])
            Q[i, 4] = K.wrap((th5 + off[4]) * sg[4])
            Q[i, 5] = K.wrap((th6 + off[5]) * sg[5])
            if wsing[a]:  # one family: both wrist slots hold the same representative
                Q[i + 1, 3], Q[i + 1, 4], Q[i + 1, 5] = Q[i, 3], Q[i, 4], Q[i, 5]
            else:
                Q[i + 1, 3] = K.wrap((th4 + math.pi + off[3]) * sg[3])
                Q[i + 1, 4] = K.wrap((-th5 + off[4]) * sg[4])
                Q[i + 1, 5] = K.wrap((th6 + math.pi + off[5]) * sg[5])


@njit(cache=True, error_model="numpy")
def _branches(c, target, q1_free, q4_free):
    """:func:`_raw` of one TCP ``target`` (4x4): ``R`` (8, 6), exists (8,), singular (8,)."""
    w = np.empty(80 + 3 * LANES)
    Tf = w[0:16].reshape(4, 4)
    tmp = w[16:32].reshape(4, 4)
    R = w[32:80].reshape(8, 6)
    b = np.empty(20, np.bool_)
    v, sg, wsing = b[0:8], b[8:16], b[16:20]
    K.family_frame(c, target, Tf, tmp)
    _raw(c, Tf, q1_free, q4_free, R, v, sg, tmp, False, w[80:].reshape(3, LANES), wsing)  # no trig: tmp unused
    return R, v, sg


@njit(cache=True, error_model="numpy")
def single(c, target, q1_free, q4_free, limits, validate, out):
    """Every solution of one TCP ``target`` (4x4) of an exact model into ``out``: the returns of
    :func:`.kernels.post_single` (the target copied into ``out`` and, with ``validate``, checked first: :func:`.kernels.take_target`)."""
    T, ok = K.take_target(target, out, validate)
    if not ok:
        return K.INVALID_TARGET
    R, v, sg = _branches(c, T, q1_free, q4_free)
    return K.post_single(c, T, R, v, sg, limits, 0, 0.0, 0.0, out)


@njit(cache=True, error_model="numpy")
def single_snapped(c, target, q1_free, q4_free, limits, validate, out):
    """:func:`single` of a snapped model: every branch refined on the robot's chain first
    (:func:`.kernels.refine_raw`; a kernel of its own, so that an exact model compiles no Newton step)."""
    T, ok = K.take_target(target, out, validate)
    if not ok:
        return K.INVALID_TARGET
    R, v, sg = _branches(c, T, q1_free, q4_free)
    n_bad, bad_pos, bad_ori = K.refine_raw(c, T, R, v)
    return K.post_single(c, T, R, v, sg, limits, n_bad, bad_pos, bad_ori, out)


@njit(cache=True, inline="always", error_model="numpy")
def _frame(p, te, k, cpsi, spsi, Tt, Tf):
    """The scalars :func:`_model_residual` reads, as one tuple: ``a1, b, c1, c2, c4`` and ``k,
    cos psi3, sin psi3`` (the elbow's ``hypot(a2, c3)`` and the cosine and sine of ``atan2(a2,
    c3)``), the TCP ``te`` in the end frame, the target's position in the family base frame
    (``Tt = pre @ target``) and the rotation of its family end frame ``Tf``."""
    return (p[0], p[2], p[3], p[4], p[6], k, cpsi, spsi, te[0], te[1], te[2], Tt[0, 3], Tt[1, 3], Tt[2, 3],
            Tf[0, 0], Tf[0, 1], Tf[0, 2], Tf[1, 0], Tf[1, 1], Tf[1, 2], Tf[2, 0], Tf[2, 1], Tf[2, 2])


@njit(cache=True, inline="always", error_model="numpy")
def _model_residual(g, cs1, s1, cs2, s2, cp, sp, c4_, s4, c5, s5, c6, s6):
    """TCP position [m] and rotation [rad] residuals of the OPW model's forward kinematics at the
    paper angles of cosines and sines ``(cs1, s1)`` (t1), ``(cs2, s2)`` (t2), ``(cp, sp)``
    (t2 + t3), then t4, t5, t6; ``g``: :func:`_frame`. Straight-line code: a loop of calls
    compiles to SIMD code."""
    a1, b, c1, c2, c4, k, cpsi, spsi, te0, te1, te2, px, py, pz, f00, f01, f02, f10, f11, f12, f20, f21, f22 = g
    cx1 = c2 * s2 + k * (sp * cpsi + cp * spsi) + a1
    cz1 = c2 * cs2 + k * (cp * cpsi - sp * spsi)
    Cx, Cy, Cz = cx1 * cs1 - b * s1, cx1 * s1 + b * cs1, cz1 + c1
    r00, r01, r02 = cs1 * cp, -s1, cs1 * sp  # Rz(t1) Ry(t2 + t3)
    r10, r11, r12 = s1 * cp, cs1, s1 * sp
    r20, r22 = -sp, cp
    e00, e01, e02 = c4_ * c5 * c6 - s4 * s6, -c4_ * c5 * s6 - s4 * c6, c4_ * s5  # Rz(t4) Ry(t5) Rz(t6)
    e10, e11, e12 = s4 * c5 * c6 + c4_ * s6, -s4 * c5 * s6 + c4_ * c6, s4 * s5
    e20, e21, e22 = -s5 * c6, s5 * s6, c5
    m00 = r00 * e00 + r01 * e10 + r02 * e20
    m01 = r00 * e01 + r01 * e11 + r02 * e21
    m02 = r00 * e02 + r01 * e12 + r02 * e22
    m10 = r10 * e00 + r11 * e10 + r12 * e20
    m11 = r10 * e01 + r11 * e11 + r12 * e21
    m12 = r10 * e02 + r11 * e12 + r12 * e22
    m20 = r20 * e00 + r22 * e20
    m21 = r20 * e01 + r22 * e21
    m22 = r20 * e02 + r22 * e22
    # TCP: end frame (wrist centre + c4 along its z) then the TCP's offset te in that frame
    dx = Cx + c4 * m02 + m00 * te0 + m01 * te1 + m02 * te2 - px
    dy = Cy + c4 * m12 + m10 * te0 + m11 * te1 + m12 * te2 - py
    dz = Cz + c4 * m22 + m20 * te0 + m21 * te1 + m22 * te2 - pz
    tr = m00 * f00 + m10 * f10 + m20 * f20 + m01 * f01 + m11 * f11 + m21 * f21 + m02 * f02 + m12 * f12 + m22 * f22
    x = m02 * f01 + m12 * f11 + m22 * f21 - (m01 * f02 + m11 * f12 + m21 * f22)
    y = m00 * f02 + m10 * f12 + m20 * f22 - (m02 * f00 + m12 * f10 + m22 * f20)
    z = m01 * f00 + m11 * f10 + m21 * f20 - (m00 * f01 + m10 * f11 + m20 * f21)
    # the rotation angle from its sine and cosine
    return math.sqrt(dx * dx + dy * dy + dz * dz), K.atan2(0.5 * math.sqrt(x * x + y * y + z * z), 0.5 * (tr - 1.0))


@njit(cache=True, error_model="numpy")
def _forward_residual(off, sg, g, Qn, i):
    """:func:`_model_residual` of ``q = Qn[i]`` from fresh sines and cosines of its joint values
    (``off``, ``sg``: the joint offsets and sign corrections; ``g``: :func:`_frame`)."""
    q = Qn[i]
    s1, cs1 = K.sincos(q[0] * sg[0] - off[0])
    t2 = q[1] * sg[1] - off[1]
    s2, cs2 = K.sincos(t2)
    sp, cp = K.sincos(t2 + q[2] * sg[2] - off[2])
    s4, c4 = K.sincos(q[3] * sg[3] - off[3])
    s5, c5 = K.sincos(q[4] * sg[4] - off[4])
    s6, c6 = K.sincos(q[5] * sg[5] - off[5])
    return _model_residual(g, cs1, s1, cs2, s2, cp, sp, c4, s4, c5, s5, c6, s6)


@njit(cache=True, inline="always", error_model="numpy")
def _trig_residuals(g, trig, out, n):
    """``out[:, a]`` := :func:`_model_residual` of arm branch ``a < n`` from the cosines and sines
    it was derived with (``trig[:, a]``, :func:`_raw`), no new trigonometry: one loop over the
    arm branches without branches, which the compiler turns into SIMD code. ``n`` (4) must be a
    run-time value: a loop of a known 4 trips is unrolled before it can be vectorised."""
    for a in range(n):
        out[0, a], out[1, a] = _model_residual(g, trig[0, a], trig[1, a], trig[2, a], trig[3, a], trig[4, a],
                                               trig[5, a], trig[6, a], trig[7, a], trig[8, a], trig[9, a],
                                               trig[10, a], trig[11, a])


@njit(cache=True, inline="always", error_model="numpy")
def residuals(c, Tt, Tf, Qn, trig, clipped, res, arm):
    """``res[i]`` := TCP position [m] and rotation [rad] residuals of slot ``i`` of ``Qn`` (8, 6)
    by the OPW model's forward kinematics at its joint values; ``Tt`` = ``pre @ target`` (the
    target in the family base frame), ``Tf`` its family end frame; NaN rows give NaN.

    A slot that :func:`.kernels.store_batch` did not clip holds its branch's derived angles
    (``trig``, :func:`_raw`) up to whole turns (wrapping and choosing a winding add multiples of
    2 pi, nothing else): its pose is recomposed from the cosines and sines the branch was
    derived with (:func:`_trig_residuals`: the same forward model at the same angles to
    rounding, without new trigonometry; the two wrist branches of an arm posture multiply out
    to the same products, bit for bit, so they share their arm branch's residual). A slot
    with a value clipped onto a limit is measured from fresh sines and cosines of its stored
    values (:func:`_forward_residual`). ``arm`` (2, 4): scratch.
    """
    el = c[_L.elbow]
    g = _frame(c[_L.opw], c[_L.tcp_end], el[0], el[2], el[3], Tt, Tf)
    _trig_residuals(g, trig, arm, Qn.shape[0] // 2)  # 4 arm branches, known at run time
    for i in range(8):
        if Qn[i, 0] != Qn[i, 0]:
            res[i, 0] = res[i, 1] = np.nan
        elif clipped[i]:  # rare: a call (not inlined into the pose loop)
            res[i, 0], res[i, 1] = _forward_residual(c[_L.offsets], c[_L.signs], g, Qn, i)
        else:
            a = int(c[_L.order][i]) >> 1
            res[i, 0], res[i, 1] = arm[0, a], arm[1, a]


@njit(cache=True, nogil=True, error_model="numpy")
def batch(c, targets, limits, Q, valid, inl, sing, pos, ori):
    """All 8 slots of each of ``targets`` (N, 4, 4) of an exact model into ``Q`` (N, 8, 6) and the
    masks and residuals (N, 8): see the module docstring."""
    Tf, Tt, R, res, v, sg, clipped = K.batch_scratch()
    pre, post = c[_L.pre].reshape(4, 4), c[_L.post].reshape(4, 4)
    trig = np.empty((TRIG, 4))
    arm = np.empty((2, 4))
    lanes = np.empty((3, LANES))
    wsing = np.empty(4, np.bool_)
    for n in range(targets.shape[0]):
        K.mat4(pre, targets[n], Tt)
        K.mat4(Tt, post, Tf)
        _raw(c, Tf, 0.0, 0.0, R, v, sg, trig, True, lanes, wsing)
        K.store_batch(c, n, R, v, sg, limits, Q, inl, sing, clipped)
        residuals(c, Tt, Tf, Q[n], trig, clipped, res, arm)
        K.finish_batch(c, n, res, Q, valid, inl, pos, ori)


@njit(cache=True, nogil=True, error_model="numpy")
def batch_snapped(c, targets, limits, Q, valid, inl, sing, pos, ori):
    """:func:`batch` of a snapped model: each branch refined and measured on the robot's chain."""
    Tf, Tt, R, res, v, sg, clipped = K.batch_scratch()
    pre, post = c[_L.pre].reshape(4, 4), c[_L.post].reshape(4, 4)
    trig = np.empty((TRIG, 4))
    lanes = np.empty((3, LANES))
    wsing = np.empty(4, np.bool_)
    for n in range(targets.shape[0]):
        K.mat4(pre, targets[n], Tt)
        K.mat4(Tt, post, Tf)
        _raw(c, Tf, 0.0, 0.0, R, v, sg, trig, False, lanes, wsing)
        K.refine_raw(c, targets[n], R, v)
        K.store_batch(c, n, R, v, sg, limits, Q, inl, sing, clipped)
        K.chain_residuals(c, targets[n], Q[n], res)
        K.finish_batch(c, n, res, Q, valid, inl, pos, ori)
