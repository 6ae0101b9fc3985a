"""Compiled kernels of the OPW family: the inverse of :func:`kr16kin.ik.closed_form.opw.inverse`
pose by pose in scalar code, and its single-pose and batched entries.

* :func:`raw`: the 8 raw branches of one family-frame pose (the numpy reference's formulas,
  with the sines and cosines of A1 and of the elbow angle taken algebraically);
* :func:`single`: one TCP target -> :func:`kernels.post_single <.kernels.post_single>`'s
  every in-limit solution, residuals by the robot's chain, labels;
* :func:`batch`: ``(N, 4, 4)`` TCP targets -> 8 slots each, with ``valid`` meaning "exists
  and reproduces the target": each slot's residuals measured by :func:`residuals`, the OPW
  model's own forward kinematics evaluated at the slot's joint values (fresh sines and
  cosines), which check 8 of :mod:`.detect` proved equal to the robot's FK to
  ``TOL.family_fk`` at load; a snapped family is refined and measured on the robot's chain.

Constants: one vector of layout :data:`LAYOUT` (:data:`.kernels.COMMON` plus the OPW lengths
``a1, a2, b, c1, c2, c3, c4``, the joint offsets and the sign corrections).
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from . import kernels as K

__all__ = ["LAYOUT", "raw", "single", "batch", "residuals"]

LAYOUT = K.COMMON.extend("opw", opw=7, offsets=6, signs=6)
_L = LAYOUT.at


@njit(cache=True, error_model="numpy")
def raw(c, T, q1_free, q4_free, Q, valid, sing):
    """The 8 raw branches of one end-frame pose ``T`` (4x4, family frame) into ``Q`` (8, 6), robot convention."""
    p, off, sg = c[_L.opw], c[_L.offsets], c[_L.signs]
    exact, reach, singular = c[_L.tol_exact], c[_L.tol_reach], c[_L.tol_singular]
    dmax = 1.0 - c[_L.tol_snap_seed] * c[_L.refined]  # a snapped model: double roots kept apart
    a1, a2, b, c1, c2, c3, c4 = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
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
    base = q1_free * sg[0] - off[0] if on_axis else math.atan2(Cy, Cx)
    k = math.hypot(a2, c3)
    psi3 = math.atan2(a2, c3)
    cpsi, spsi = (c3 / k, a2 / k) if k > 0.0 else (1.0, 0.0)
    nz = Cz - c1
    for s in range(2):
        cx1 = m if s == 0 else -m
        th1 = base - math.atan2(b, cx1)
        if on_axis or m2 < 0.0:
            st1, ct1 = K.sincos(th1)
        else:  # cos/sin(atan2(Cy, Cx) - atan2(b, cx1)), hypot(b, cx1) = rho
            ct1, st1 = (Cx * cx1 + Cy * b) / rho2, (Cy * cx1 - Cx * b) / rho2
        # rows of Rz(th1)^T R: u (x), v (y); R's third row is T[2, :3]
        u0 = ct1 * T[0, 0] + st1 * T[1, 0]
        u1 = ct1 * T[0, 1] + st1 * T[1, 1]
        u2 = ct1 * T[0, 2] + st1 * T[1, 2]
        v0 = -st1 * T[0, 0] + ct1 * T[1, 0]
        v1 = -st1 * T[0, 1] + ct1 * T[1, 1]
        v2 = -st1 * T[0, 2] + ct1 * T[1, 2]
        nx = cx1 - a1
        D = (nx * nx + nz * nz - c2 * c2 - k * k) / (2.0 * c2 * k)
        ok = abs(D) <= 1.0 + reach and m2 >= 0.0
        D = min(dmax, max(-dmax, D))
        bacos = math.acos(D)
        sacos = math.sqrt((1.0 - D) * (1.0 + D))  # 1 - D is exact near the stretched arm (D close to 1)
        base2 = math.atan2(nx, nz)
        r = math.sqrt(nx * nx + nz * nz)
        cB, sB = (nz / r, nx / r) if r > 0.0 else (1.0, 0.0)  # cos/sin(base2)
        for e in range(2):
            beta, sb = (bacos, sacos) if e == 0 else (-bacos, -sacos)
            th3 = beta - psi3
            gx, gy = c2 + k * D, k * sb
            th2 = base2 - math.atan2(gy, gx)
            # cos/sin of phi = th2 + th3 = base2 - gamma + beta - psi3, by angle addition
            rg = math.sqrt(gx * gx + gy * gy)
            cg, sgm = (gx / rg, gy / rg) if rg > 0.0 else (1.0, 0.0)
            ca, sa = cB * cg + sB * sgm, sB * cg - cB * sgm
            ca, sa = ca * D - sa * sb, sa * D + ca * sb
            cp, sp = ca * cpsi + sa * spsi, sa * cpsi - ca * spsi
            M00 = cp * u0 - sp * T[2, 0]
            M01 = cp * u1 - sp * T[2, 1]
            M02 = cp * u2 - sp * T[2, 2]
            M22 = sp * u2 + cp * T[2, 2]
            M10, M11, M12 = v0, v1, v2
            s5 = math.hypot(M02, M12)
            th5 = math.atan2(s5, M22)
            th4 = math.atan2(M12, M02)
            wsing = s5 < exact
            if wsing:
                th4 = q4_free * sg[3] - off[3]
                th5 = 0.0 if M22 >= 0 else math.pi
            if M22 >= 0:
                th6 = math.atan2(M10 - M01, M00 + M11) - th4
            else:
                th6 = th4 - math.atan2(-(M10 + M01), -(M00 - M11))
            flag = ok and (s5 < singular or abs(sb) < singular or m < singular)
            i = 4 * s + 2 * e
            valid[i] = valid[i + 1] = ok
            sing[i] = sing[i + 1] = flag
            if not ok:
                for j in range(6):
                    Q[i, j] = Q[i + 1, j] = np.nan
                continue
            Q[i, 0] = Q[i + 1, 0] = K.wrap((th1 + off[0]) * sg[0])
            Q[i, 1] = Q[i + 1, 1] = K.wrap((th2 + off[1]) * sg[1])
            Q[i, 2] = Q[i + 1, 2] = K.wrap((th3 + off[2]) * sg[2])
            Q[i, 3] = K.wrap((th4 + off[3]) * sg[3])
            Q[i, 4] = K.wrap((th5 + off[4]) * sg[4])
            Q[i, 5] = K.wrap((th6 + off[5]) * sg[5])
            if wsing:  # one family: both wrist slots hold the same representative
                Q[i + 1, 3], Q[i + 1, 4], Q[i + 1, 5] = Q[i, 3], Q[i, 4], Q[i, 5]
            else:
                Q[i + 1, 3] = K.wrap((th4 + math.pi + off[3]) * sg[3])
                Q[i + 1, 4] = K.wrap((-th5 + off[4]) * sg[4])
                Q[i + 1, 5] = K.wrap((th6 + math.pi + off[5]) * sg[5])


@njit(cache=True, error_model="numpy")
def single(c, target, q1_free, q4_free, limits):
    """Every solution of one TCP ``target`` (4x4): the returns of :func:`.kernels.post_single`."""
    w = np.empty(80)
    Tf = w[0:16].reshape(4, 4)
    tmp = w[16:32].reshape(4, 4)
    R = w[32:80].reshape(8, 6)
    v = np.empty(8, np.bool_)
    sg = np.empty(8, np.bool_)
    K.family_frame(c, target, Tf, tmp)
    raw(c, Tf, q1_free, q4_free, R, v, sg)
    n_bad, bad_pos, bad_ori = K.refine_raw(c, target, R, v) if c[_L.refined] != 0.0 else (0, 0.0, 0.0)
    return K.post_single(c, target, R, v, sg, limits, n_bad, bad_pos, bad_ori)


@njit(cache=True, inline="always", error_model="numpy")
def residuals(c, Tt, Tf, Qn, res):
    """``res[i]`` := TCP position [m] and rotation [rad] residuals of slot ``i`` of ``Qn`` (8, 6)
    by the OPW model's forward kinematics at its joint values; ``Tt`` = ``pre @ target`` (the
    target in the family base frame), ``Tf`` its family end frame. NaN rows give NaN."""
    p, off, sg, te = c[_L.opw], c[_L.offsets], c[_L.signs], c[_L.tcp_end]
    a1, a2, b, c1, c2, c3, c4 = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    k = math.hypot(a2, c3)
    cpsi, spsi = (c3 / k, a2 / k) if k > 0.0 else (1.0, 0.0)
    pq0 = pq1 = pq2 = math.nan
    r00 = r01 = r02 = r10 = r11 = r12 = r20 = r21 = r22 = Cx = Cy = Cz = 0.0
    for i in range(8):
        q = Qn[i]
        if q[0] != q[0]:
            res[i, 0] = res[i, 1] = np.nan
            continue
        if not (q[0] == pq0 and q[1] == pq1 and q[2] == pq2):  # the arm: shared by the two wrist slots
            pq0, pq1, pq2 = q[0], q[1], q[2]
            t1, t2 = q[0] * sg[0] - off[0], q[1] * sg[1] - off[1]
            s1, cs1 = K.sincos(t1)
            s2, cs2 = K.sincos(t2)
            sp, cp = K.sincos(t2 + q[2] * sg[2] - off[2])
            cx1 = c2 * s2 + k * (sp * cpsi + cp * spsi) + a1
            cz1 = c2 * cs2 + k * (cp * cpsi - sp * spsi)
            Cx, Cy, Cz = cx1 * cs1 - b * s1, cx1 * s1 + b * cs1, cz1 + c1
            r00, r01, r02 = cs1 * cp, -s1, cs1 * sp  # Rz(t1) Ry(t2 + t3)
            r10, r11, r12 = s1 * cp, cs1, s1 * sp
            r20, r21, r22 = -sp, 0.0, cp
        s4, c4_ = K.sincos(q[3] * sg[3] - off[3])
        s5, c5 = K.sincos(q[4] * sg[4] - off[4])
        s6, c6 = K.sincos(q[5] * sg[5] - off[5])
        e00, e01, e02 = c4_ * c5 * c6 - s4 * s6, -c4_ * c5 * s6 - s4 * c6, c4_ * s5  # Rz(t4) Ry(t5) Rz(t6)
        e10, e11, e12 = s4 * c5 * c6 + c4_ * s6, -s4 * c5 * s6 + c4_ * c6, s4 * s5
        e20, e21, e22 = -s5 * c6, s5 * s6, c5
        m00 = r00 * e00 + r01 * e10 + r02 * e20
        m01 = r00 * e01 + r01 * e11 + r02 * e21
        m02 = r00 * e02 + r01 * e12 + r02 * e22
        m10 = r10 * e00 + r11 * e10 + r12 * e20
        m11 = r10 * e01 + r11 * e11 + r12 * e21
        m12 = r10 * e02 + r11 * e12 + r12 * e22
        m20 = r20 * e00 + r21 * e10 + r22 * e20
        m21 = r20 * e01 + r21 * e11 + r22 * e21
        m22 = r20 * e02 + r21 * e12 + r22 * e22
        # TCP: end frame (wrist centre + c4 along its z) then the TCP's offset te in that frame
        dx = Cx + c4 * m02 + m00 * te[0] + m01 * te[1] + m02 * te[2] - Tt[0, 3]
        dy = Cy + c4 * m12 + m10 * te[0] + m11 * te[1] + m12 * te[2] - Tt[1, 3]
        dz = Cz + c4 * m22 + m20 * te[0] + m21 * te[1] + m22 * te[2] - Tt[2, 3]
        res[i, 0] = math.sqrt(dx * dx + dy * dy + dz * dz)
        tr = m00 * Tf[0, 0] + m10 * Tf[1, 0] + m20 * Tf[2, 0] + m01 * Tf[0, 1] + m11 * Tf[1, 1] + m21 * Tf[2, 1] \
            + m02 * Tf[0, 2] + m12 * Tf[1, 2] + m22 * Tf[2, 2]
        x = m02 * Tf[0, 1] + m12 * Tf[1, 1] + m22 * Tf[2, 1] - (m01 * Tf[0, 2] + m11 * Tf[1, 2] + m21 * Tf[2, 2])
        y = m00 * Tf[0, 2] + m10 * Tf[1, 2] + m20 * Tf[2, 2] - (m02 * Tf[0, 0] + m12 * Tf[1, 0] + m22 * Tf[2, 0])
        z = m01 * Tf[0, 0] + m11 * Tf[1, 0] + m21 * Tf[2, 0] - (m00 * Tf[0, 1] + m10 * Tf[1, 1] + m20 * Tf[2, 1])
        res[i, 1] = math.atan2(0.5 * math.sqrt(x * x + y * y + z * z), 0.5 * (tr - 1.0))


@njit(cache=True, error_model="numpy")
def batch(c, targets, limits, Q, valid, inl, sing, pos, ori):
    """All 8 slots of each of ``targets`` (N, 4, 4) into ``Q`` (N, 8, 6) and the masks and
    residuals (N, 8): see the module docstring."""
    w = np.empty(112)
    Tf = w[0:16].reshape(4, 4)
    Tt = w[16:32].reshape(4, 4)
    R = w[32:80].reshape(8, 6)
    res = w[80:96].reshape(8, 2)
    v = np.empty(8, np.bool_)
    sg = np.empty(8, np.bool_)
    refined = c[_L.refined] != 0.0
    pre, post = c[_L.pre].reshape(4, 4), c[_L.post].reshape(4, 4)
    for n in range(targets.shape[0]):
        K.mat4(pre, targets[n], Tt)
        K.mat4(Tt, post, Tf)
        raw(c, Tf, 0.0, 0.0, R, v, sg)
        if refined:
            K.refine_raw(c, targets[n], R, v)
        K.store_batch(c, n, R, v, sg, limits, Q, inl, sing)
        if refined:
            K.chain_residuals(c, targets[n], Q[n], res)
        else:
            residuals(c, Tt, Tf, Q[n], res)
        K.finish_batch(c, n, res, Q, valid, inl, pos, ori)
