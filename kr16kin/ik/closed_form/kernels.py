"""Compiled (numba) kernels of the closed-form solver: the OPW inverse, windings, residual FK.

The numpy reference of the OPW inverse is :func:`kr16kin.ik.closed_form.opw.inverse`; the kernels here
compute the same thing pose by pose in scalar code (no temporaries), which is what makes the
single-pose call and the batched call fast:

* :func:`opw_batch`: ``(N, 4, 4)`` TCP targets -> the 8 branches ``(N, 8, 6)`` with the tool
  frame, the family frames, the branch order and (optionally) the in-limit representative
  of each branch applied, plus the masks ``valid``, ``within_limits`` and ``singular``;
* :func:`opw_single`: one TCP target -> every in-limit solution (every winding), without
  duplicates, each with its residuals measured by the robot's own forward kinematics (the
  chain of Pinocchio joint placements and axes, not the OPW parameters), its limit flag and
  its KUKA Status/Turn, computed by the same rule as :func:`kr16kin.ik.result.label_branches`;
* :func:`ur_raw`, :func:`ur_single`: the same for the UR family (:mod:`kr16kin.ik.closed_form.ur`), whose
  inverse is not OPW's; ``ur_single`` ends in the same :func:`post_single`.

Every compiled function that calls another lives in this file: numba's disk cache does not
notice when a function in another file that a cached kernel calls has changed.

Compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["opw_batch", "opw_single", "post_single", "post_batch", "pack_params", "pack_constants",
           "ur_raw", "ur_single"]

_TWO_PI = 2.0 * math.pi
_EXACT_TOL = 1e-12
_REACH_TOL = 1e-10
_SINGULAR_TOL = 1e-6
_LIMIT_TOL = 1e-10
_DUPLICATE_TOL = 1e-7
_LIMIT_FLAG_TOL = 1e-12
_POSITION_TOL = 1e-9  # = kr16kin.ik.result.POSITION_TOL
_ORIENTATION_TOL = 1e-9  # = kr16kin.ik.result.ORIENTATION_TOL  # within_limits as make_result: lower - 1e-12 <= q <= upper + 1e-12


def pack_params(p) -> np.ndarray:
    """``[a1, a2, b, c1, c2, c3, c4, offsets(6), sign_corrections(6)]`` of an :class:`~kr16kin.ik.closed_form.opw.OPWParameters`."""
    return np.array([p.a1, p.a2, p.b, p.c1, p.c2, p.c3, p.c4, *p.offsets, *p.sign_corrections], dtype=float)


@njit(cache=True, inline="always", error_model="numpy")
def _wrap(a):
    """``a`` wrapped to (-pi, pi] (loops: the arguments here are within a few turns)."""
    while a > math.pi:
        a -= _TWO_PI
    while a <= -math.pi:
        a += _TWO_PI
    return a


@njit(cache=True, inline="always", error_model="numpy")
def _lowest(x, floor):
    """The representative ``x + 2 pi k`` nearest above ``floor`` (loops: ``x`` is within a turn of it)."""
    while x < floor:
        x += _TWO_PI
    while x - _TWO_PI >= floor:
        x -= _TWO_PI
    return x


@njit(cache=True, inline="always", error_model="numpy")
def _in_limit_rep(x, lo, hi, limits, q):
    """``q`` (6,) := ``x`` with, under ``limits``, each out-of-limit joint moved to its lowest
    representative ``x + 2 pi k`` above the lower limit (an in-limit angle is kept); True when
    every joint of ``q`` is within the limits."""
    ok = True
    for j in range(6):
        v = x[j]
        if limits and not (lo[j] - _LIMIT_TOL <= v <= hi[j] + _LIMIT_TOL):
            v = _lowest(v, lo[j] - _LIMIT_TOL)
        q[j] = v
        if v > hi[j] + _LIMIT_TOL or v < lo[j] - _LIMIT_TOL:
            ok = False
    return ok


@njit(cache=True, error_model="numpy")
def _opw_raw(prm, T, q1_free, q4_free, Q, valid, sing):
    """The 8 raw branches of one end-frame pose ``T`` (4x4, family frame) into ``Q`` (8, 6) (robot convention).

    Same formulas as :func:`kr16kin.ik.closed_form.opw.inverse`, with the sines and cosines of A1 and of
    the elbow angle taken algebraically (fewer transcendental calls).
    """
    a1, a2, b, c1, c2, c3, c4 = prm[0], prm[1], prm[2], prm[3], prm[4], prm[5], prm[6]
    Cx = T[0, 3] - c4 * T[0, 2]
    Cy = T[1, 3] - c4 * T[1, 2]
    Cz = T[2, 3] - c4 * T[2, 2]
    rho2 = Cx * Cx + Cy * Cy
    rho = math.sqrt(rho2)
    m2 = rho2 - b * b
    if 0.0 > m2 >= -2.0 * abs(b) * _REACH_TOL:  # rounding at the shoulder singularity (rho = |b|): reachable
        m2 = 0.0
    m = math.sqrt(m2) if m2 > 0.0 else 0.0
    on_axis = rho < _EXACT_TOL
    base = q1_free * prm[13] - prm[7] if on_axis else math.atan2(Cy, Cx)
    k = math.hypot(a2, c3)
    psi3 = math.atan2(a2, c3)
    cpsi, spsi = (c3 / k, a2 / k) if k > 0.0 else (1.0, 0.0)
    nz = Cz - c1
    for s in range(2):
        cx1 = m if s == 0 else -m
        th1 = base - math.atan2(b, cx1)
        if on_axis or m2 < 0.0:
            ct1, st1 = math.cos(th1), math.sin(th1)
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
        ok = abs(D) <= 1.0 + _REACH_TOL and m2 >= 0.0
        snap = abs(D) >= 1.0 - _EXACT_TOL
        if snap:
            D = 1.0 if D > 0 else -1.0
        D = min(1.0, max(-1.0, D))
        bacos = math.acos(D)
        sacos = 0.0 if snap else math.sqrt((1.0 - D) * (1.0 + D))
        base2 = math.atan2(nx, nz)
        r = math.sqrt(nx * nx + nz * nz)
        cB, sB = (nz / r, nx / r) if r > 0.0 else (1.0, 0.0)  # cos/sin(base2)
        for e in range(2):
            if e == 0 or snap:
                beta, sb = bacos, sacos
            else:
                beta, sb = -bacos, -sacos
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
            wsing = s5 < _EXACT_TOL
            if wsing:
                th4 = q4_free * prm[16] - prm[10]
                th5 = 0.0 if M22 >= 0 else math.pi
            if M22 >= 0:
                th6 = math.atan2(M10 - M01, M00 + M11) - th4
            else:
                th6 = th4 - math.atan2(-(M10 + M01), -(M00 - M11))
            flag = ok and (s5 < _SINGULAR_TOL or abs(sb) < _SINGULAR_TOL or m < _SINGULAR_TOL)
            i = 4 * s + 2 * e
            valid[i] = valid[i + 1] = ok
            sing[i] = sing[i + 1] = flag
            if not ok:
                for j in range(6):
                    Q[i, j] = Q[i + 1, j] = np.nan
                continue
            Q[i, 0] = Q[i + 1, 0] = _wrap((th1 + prm[7]) * prm[13])
            Q[i, 1] = Q[i + 1, 1] = _wrap((th2 + prm[8]) * prm[14])
            Q[i, 2] = Q[i + 1, 2] = _wrap((th3 + prm[9]) * prm[15])
            Q[i, 3] = _wrap((th4 + prm[10]) * prm[16])
            Q[i, 4] = _wrap((th5 + prm[11]) * prm[17])
            Q[i, 5] = _wrap((th6 + prm[12]) * prm[18])
            if wsing:  # one family: both wrist slots hold the same representative
                Q[i + 1, 3], Q[i + 1, 4], Q[i + 1, 5] = Q[i, 3], Q[i, 4], Q[i, 5]
            else:
                Q[i + 1, 3] = _wrap((th4 + math.pi + prm[10]) * prm[16])
                Q[i + 1, 4] = _wrap((-th5 + prm[11]) * prm[17])
                Q[i + 1, 5] = _wrap((th6 + math.pi + prm[12]) * prm[18])


@njit(cache=True, inline="always", error_model="numpy")
def _mat4(A, B, out):
    for r in range(4):
        for c in range(4):
            out[r, c] = A[r, 0] * B[0, c] + A[r, 1] * B[1, c] + A[r, 2] * B[2, c] + A[r, 3] * B[3, c]


@njit(cache=True, nogil=True, error_model="numpy")
def opw_batch(prm, order, pre, post, targets, lo, hi, limits, Q, valid, inl, sing):
    """All 8 branches of ``targets`` (N, 4, 4) into ``Q`` (N, 8, 6) and the masks (N, 8).

    ``pre @ target @ post`` is the family-frame end pose (``pre = inv(T_base_family)``,
    ``post = inv(tool) @ inv(T_family_tip)``); slot ``i`` holds raw branch ``order[i]``. With
    ``limits`` each branch is kept when in limits, else moved to its lowest in-limit
    representative where one exists (:func:`_in_limit_rep`).
    """
    N = targets.shape[0]
    Tf = np.empty((4, 4))
    tmp = np.empty((4, 4))
    R = np.empty((8, 6))
    v = np.empty(8, np.bool_)
    sg = np.empty(8, np.bool_)
    q = np.empty(6)
    pre_id = True
    for r in range(4):
        for c in range(4):
            if pre[r, c] != (1.0 if r == c else 0.0):
                pre_id = False
    for n in range(N):
        if pre_id:
            _mat4(targets[n], post, Tf)
        else:
            _mat4(pre, targets[n], tmp)
            _mat4(tmp, post, Tf)
        _opw_raw(prm, Tf, 0.0, 0.0, R, v, sg)
        for i in range(8):
            o = order[i]
            valid[n, i] = v[o]
            sing[n, i] = sg[o]
            if not v[o]:
                inl[n, i] = False
                for j in range(6):
                    Q[n, i, j] = np.nan
                continue
            ok = _in_limit_rep(R[o], lo, hi, limits, q)
            inl[n, i] = ok
            for j in range(6):
                if ok and limits:
                    Q[n, i, j] = min(hi[j], max(lo[j], q[j]))
                else:
                    Q[n, i, j] = R[o, j]


@njit(cache=True, error_model="numpy")
def _fk_rows(W, Tb, F, Q, n, out, w1):
    """TCP poses of ``Q[:n]`` through the joint tables ``W`` (6, 3, 10) into ``out[:n]`` (4x4, the
    last row not written), and the wrist points (origin of joint 5) in joint-1 coordinates into
    ``w1[:n]`` (3,).

    Each joint turns the frame by ``Rp @ Rot(axis, q) = A0 + sin q A1 + cos q A2`` (its table
    ``W[i, :, 0:9]``) after moving along the placement ``W[i, :, 9]``. The frame is kept in scalar
    locals (the array-view version this replaced took 232 ns per FK, this 142). Consecutive rows
    sharing A1-A3 share the chain up to joint 3 (the two wrist branches of one arm posture do),
    computed once.
    """
    k00 = k01 = k02 = k10 = k11 = k12 = k20 = k21 = k22 = kx = ky = kz = 0.0  # frame after joint 3
    a00 = a01 = a02 = a10 = a11 = a12 = a20 = a21 = a22 = ax = ay = az = 0.0  # frame of joint 1
    pq0 = pq1 = pq2 = math.nan
    for m in range(n):
        q = Q[m]
        if q[0] == pq0 and q[1] == pq1 and q[2] == pq2:
            i0 = 3
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = k00, k01, k02, k10, k11, k12, k20, k21, k22
            px, py, pz = kx, ky, kz
        else:
            i0 = 0
            r00, r01, r02 = Tb[0, 0], Tb[0, 1], Tb[0, 2]
            r10, r11, r12 = Tb[1, 0], Tb[1, 1], Tb[1, 2]
            r20, r21, r22 = Tb[2, 0], Tb[2, 1], Tb[2, 2]
            px, py, pz = Tb[0, 3], Tb[1, 3], Tb[2, 3]
            pq0, pq1, pq2 = q[0], q[1], q[2]
        for i in range(i0, 6):
            tx, ty, tz = W[i, 0, 9], W[i, 1, 9], W[i, 2, 9]
            px += r00 * tx + r01 * ty + r02 * tz
            py += r10 * tx + r11 * ty + r12 * tz
            pz += r20 * tx + r21 * ty + r22 * tz
            if i == 4:  # origin of joint 5, in joint-1 coordinates
                dx, dy, dz = px - ax, py - ay, pz - az
                w1[m, 0] = a00 * dx + a10 * dy + a20 * dz
                w1[m, 1] = a01 * dx + a11 * dy + a21 * dz
                w1[m, 2] = a02 * dx + a12 * dy + a22 * dz
            s, c = math.sin(q[i]), math.cos(q[i])
            m00 = W[i, 0, 0] + s * W[i, 0, 3] + c * W[i, 0, 6]
            m01 = W[i, 0, 1] + s * W[i, 0, 4] + c * W[i, 0, 7]
            m02 = W[i, 0, 2] + s * W[i, 0, 5] + c * W[i, 0, 8]
            m10 = W[i, 1, 0] + s * W[i, 1, 3] + c * W[i, 1, 6]
            m11 = W[i, 1, 1] + s * W[i, 1, 4] + c * W[i, 1, 7]
            m12 = W[i, 1, 2] + s * W[i, 1, 5] + c * W[i, 1, 8]
            m20 = W[i, 2, 0] + s * W[i, 2, 3] + c * W[i, 2, 6]
            m21 = W[i, 2, 1] + s * W[i, 2, 4] + c * W[i, 2, 7]
            m22 = W[i, 2, 2] + s * W[i, 2, 5] + c * W[i, 2, 8]
            r00, r01, r02 = (r00 * m00 + r01 * m10 + r02 * m20, r00 * m01 + r01 * m11 + r02 * m21,
                             r00 * m02 + r01 * m12 + r02 * m22)
            r10, r11, r12 = (r10 * m00 + r11 * m10 + r12 * m20, r10 * m01 + r11 * m11 + r12 * m21,
                             r10 * m02 + r11 * m12 + r12 * m22)
            r20, r21, r22 = (r20 * m00 + r21 * m10 + r22 * m20, r20 * m01 + r21 * m11 + r22 * m21,
                             r20 * m02 + r21 * m12 + r22 * m22)
            if i == 0:
                ax, ay, az = px, py, pz
                a00, a01, a02, a10, a11, a12, a20, a21, a22 = r00, r01, r02, r10, r11, r12, r20, r21, r22
            elif i == 2:
                kx, ky, kz = px, py, pz
                k00, k01, k02, k10, k11, k12, k20, k21, k22 = r00, r01, r02, r10, r11, r12, r20, r21, r22
        for k in range(4):
            out[m, 0, k] = r00 * F[0, k] + r01 * F[1, k] + r02 * F[2, k]
            out[m, 1, k] = r10 * F[0, k] + r11 * F[1, k] + r12 * F[2, k]
            out[m, 2, k] = r20 * F[0, k] + r21 * F[1, k] + r22 * F[2, k]
        out[m, 0, 3] += px
        out[m, 1, 3] += py
        out[m, 2, 3] += pz


#: Length of the float constants of :func:`post_single` (a family's own single-pose kernel,
#: :func:`ur_single`, appends its constants after them).
CF_SIZE = 279


def pack_constants(prm, order, pre, post, lo, hi, maxrep, W, Tb, F, forward, phi) -> tuple[np.ndarray, np.ndarray]:
    """The constants of :func:`opw_single` as one float and one int array (fewer arguments: less call overhead)."""
    cf = np.concatenate([np.ravel(x) for x in (prm, pre, post, lo, hi, W, Tb, F, forward, [phi])]).astype(float)
    assert cf.shape == (CF_SIZE,), cf.shape
    ci = np.concatenate([np.ravel(order), np.ravel(maxrep)]).astype(np.int64)
    return cf, ci


@njit(cache=True, error_model="numpy")
def opw_single(cf, ci, target, q1_free, q4_free, limits):
    """Every solution of one TCP ``target`` (4x4): see the module docstring.

    ``cf, ci``: from :func:`pack_constants`. Returns ``(f, b)`` with, for K solutions (two arrays,
    not five: each returned array costs a few hundred ns of boxing)::

        f = [n_geo, success, Q (K*6), pos (K), ori (K), slot (K), 64 * status + turn (K)]
        b = [within_limits (K), singular (K)]

    ``n_geo``: geometric branches found (before limits); ``success`` (1.0/0.0): some solution
    within 1e-9 m and 1e-9 rad; slots and labels are int64 (read them with ``f.view(np.int64)``).
    """
    prm = cf[0:19]
    pre = cf[19:35].reshape(4, 4)
    post = cf[35:51].reshape(4, 4)
    wf = np.empty(80)
    Tf = wf[0:16].reshape(4, 4)
    tmp = wf[16:32].reshape(4, 4)
    R = wf[32:80].reshape(8, 6)
    v = np.empty(8, np.bool_)
    sg = np.empty(8, np.bool_)
    _mat4(pre, target, tmp)
    _mat4(tmp, post, Tf)
    _opw_raw(prm, Tf, q1_free, q4_free, R, v, sg)
    return post_single(cf, ci, target, R, v, sg, limits)


@njit(cache=True, error_model="numpy")
def post_single(cf, ci, target, R, v, sg, limits):
    """Steps 3-5 of :func:`opw_single` for raw branches ``R`` (8, 6) of any family (``v``: exists,
    ``sg``: singular), so that a family with its own inverse (UR) shares them. Same returns."""
    lo = cf[51:57]
    hi = cf[57:63]
    W = cf[63:243].reshape(6, 3, 10)
    Tb = cf[243:259].reshape(4, 4)
    F = cf[259:275].reshape(4, 4)
    forward = cf[275:278]
    phi = cf[278]
    order = ci[0:8]
    maxrep = ci[8:14]
    cap = 8
    for j in range(6):
        cap *= maxrep[j]
    # all scratch space in two allocations (views below)
    wf = np.empty(6 + 6 + 48 + 128 + 24 + 24 + 6 * cap)
    wi = np.empty(cap + 20, np.int64)
    base = wf[0:6]
    cand = wf[6:12]
    Qfk = wf[12:60].reshape(8, 6)  # the first solution of each slot, for the residual FK
    Tfk = wf[60:188].reshape(8, 4, 4)
    w1 = wf[188:212].reshape(8, 3)
    res = wf[212:236].reshape(8, 3)  # pos, ori, back per FK row
    Q = wf[236:236 + 6 * cap].reshape(cap, 6)
    slot = wi[0:cap]
    nrep = wi[cap:cap + 6]
    idx = wi[cap + 6:cap + 12]
    row = wi[cap + 12:cap + 20]  # FK row of each slot
    K = 0
    n_geo = 0
    for i in range(8):
        o = order[i]
        if not v[o]:
            continue
        n_geo += 1
        total = 1
        for j in range(6):
            x = R[o, j]
            if limits:
                x = _lowest(x, lo[j] - _LIMIT_TOL)
                nrep[j] = 1 + int(math.floor((hi[j] + _LIMIT_TOL - x) / _TWO_PI)) if x <= hi[j] + _LIMIT_TOL else 0
            else:
                nrep[j] = 1
            base[j] = x
            total *= nrep[j]
        for j in range(6):
            idx[j] = 0
        for _ in range(total):
            for j in range(6):
                x = base[j] + _TWO_PI * idx[j]
                cand[j] = min(hi[j], max(lo[j], x)) if limits else x
            dup = False
            # Only branches flagged singular can coincide: two branches within _DUPLICATE_TOL share
            # a double root whose sine is then under the flag's threshold (OPW: the elbow's sin(beta),
            # the shoulder's m, the wrist's sin(A5); UR: its three double-root sines), and the flag
            # is set on both. Generic poses skip the O(K^2) comparison.
            for kk in range(K if sg[o] else 0):
                if slot[kk] == i or not sg[order[slot[kk]]]:  # windings of one branch differ by 2 pi
                    continue
                dmax = 0.0
                for j in range(6):
                    d = cand[j] - Q[kk, j]
                    if not limits:
                        d = d - _TWO_PI * round(d / _TWO_PI)
                    d = abs(d)
                    if d > dmax:
                        dmax = d
                        if dmax >= _DUPLICATE_TOL:
                            break
                if dmax < _DUPLICATE_TOL:
                    dup = True
                    break
            if not dup:
                for j in range(6):
                    Q[K, j] = cand[j]
                slot[K] = i
                K += 1
            for j in range(5, -1, -1):  # next winding (odometer over the joints)
                idx[j] += 1
                if idx[j] < nrep[j]:
                    break
                idx[j] = 0
    f = np.empty(2 + 10 * K)
    fi = f.view(np.int64)  # slots and label codes: int64 in the float array's last 2K places
    b = np.empty(2 * K, np.bool_)
    # Residuals by FK of each geometric branch (slot); its windings q + 2 pi k are the same pose
    # and share them. Branch labels need the wrist point, also from this FK.
    n_fk = 0
    for sl in range(8):
        row[sl] = -1
    for kk in range(K):
        sl = slot[kk]
        if row[sl] < 0:
            row[sl] = n_fk
            for j in range(6):
                Qfk[n_fk, j] = Q[kk, j]
            n_fk += 1
    _fk_rows(W, Tb, F, Qfk, n_fk, Tfk, w1)
    for n in range(n_fk):
        T = Tfk[n]
        dx, dy, dz = T[0, 3] - target[0, 3], T[1, 3] - target[1, 3], T[2, 3] - target[2, 3]
        res[n, 0] = math.sqrt(dx * dx + dy * dy + dz * dz)
        # rotation angle of M = T_R^T target_R, from its trace and skew part
        tr = 0.0
        for r in range(3):
            tr += T[0, r] * target[0, r] + T[1, r] * target[1, r] + T[2, r] * target[2, r]
        m21 = T[0, 2] * target[0, 1] + T[1, 2] * target[1, 1] + T[2, 2] * target[2, 1]
        m12 = T[0, 1] * target[0, 2] + T[1, 1] * target[1, 2] + T[2, 1] * target[2, 2]
        m02 = T[0, 0] * target[0, 2] + T[1, 0] * target[1, 2] + T[2, 0] * target[2, 2]
        m20 = T[0, 2] * target[0, 0] + T[1, 2] * target[1, 0] + T[2, 2] * target[2, 0]
        m10 = T[0, 1] * target[0, 0] + T[1, 1] * target[1, 0] + T[2, 1] * target[2, 0]
        m01 = T[0, 0] * target[0, 1] + T[1, 0] * target[1, 1] + T[2, 0] * target[2, 1]
        ax = math.sqrt((m21 - m12) ** 2 + (m02 - m20) ** 2 + (m10 - m01) ** 2)
        res[n, 1] = math.atan2(0.5 * ax, 0.5 * (tr - 1.0))
        res[n, 2] = 1.0 if w1[n, 0] * forward[0] + w1[n, 1] * forward[1] + w1[n, 2] * forward[2] < 0 else 0.0
    success = False
    for kk in range(K):
        q = Q[kk]
        sl = slot[kk]
        n = row[sl]
        f[2 + 6 * K + kk] = res[n, 0]
        f[2 + 7 * K + kk] = res[n, 1]
        if res[n, 0] <= _POSITION_TOL and res[n, 1] <= _ORIENTATION_TOL:
            success = True
        inside = True
        t = 0
        for j in range(6):
            f[2 + 6 * kk + j] = q[j]
            if q[j] < lo[j] - _LIMIT_FLAG_TOL or q[j] > hi[j] + _LIMIT_FLAG_TOL:
                inside = False
            if q[j] < 0:
                t |= 1 << j
        up = _wrap(q[2] - phi) >= 0
        flip = q[4] <= 0
        fi[2 + 8 * K + kk] = sl
        fi[2 + 9 * K + kk] = 64 * (int(res[n, 2] > 0) | (int(up) << 1) | (int(flip) << 2)) + t
        b[kk] = inside
        b[K + kk] = sg[order[sl]]
    f[0] = n_geo
    f[1] = 1.0 if success else 0.0
    return f, b


@njit(cache=True, nogil=True, error_model="numpy")
def post_batch(Q, lo, hi, limits, valid, inl):
    """In place on raw branches ``Q`` (N, 8, 6) of any family: with ``limits`` each existing
    branch kept when in limits, else moved to its lowest in-limit representative where one
    exists (:func:`_in_limit_rep`); ``valid``/``inl`` (N, 8)."""
    q = np.empty(6)
    for n in range(Q.shape[0]):
        for i in range(8):
            if Q[n, i, 0] != Q[n, i, 0]:  # NaN: no such branch
                valid[n, i] = False
                inl[n, i] = False
                continue
            valid[n, i] = True
            ok = _in_limit_rep(Q[n, i], lo, hi, limits, q)
            inl[n, i] = ok
            if ok and limits:
                for j in range(6):
                    Q[n, i, j] = min(hi[j], max(lo[j], q[j]))


# ----------------------------------------------------------------------------- UR family
#
# The compiled UR inverse (the numpy reference is kr16kin.ik.closed_form.ur._solve; tests/test_ur.py checks
# that both agree) and its single-pose entry. They live here, with post_single, because numba's
# disk cache does not follow calls into other files: a kernel cached in one file keeps the
# compiled code of a function of another file after that function changes.

#: = kr16kin.ik.closed_form.ur.REACH_TOL, SINGULAR_TOL, WRIST_EXACT, WRIST_NEAR (documented there).
UR_REACH_TOL = 1e-10
UR_SINGULAR_TOL = 1e-6
UR_WRIST_EXACT = 1e-13
UR_WRIST_NEAR = 1e-6


@njit(cache=True, inline="always")
def _ur_cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, inline="always")
def _ur_rot3(h0, h1, h2, c, s, x0, x1, x2):
    """Rotate ``x`` about the unit axis ``h`` by the angle of cosine ``c``, sine ``s`` (Rodrigues)."""
    k0, k1, k2 = _ur_cross(h0, h1, h2, x0, x1, x2)
    d = (h0 * x0 + h1 * x1 + h2 * x2) * (1.0 - c)
    return x0 * c + k0 * s + h0 * d, x1 * c + k1 * s + h1 * d, x2 * c + k2 * s + h2 * d


@njit(cache=True, inline="always")
def _ur_wrap_pi(x):
    """``x`` wrapped to (-pi, pi], as ``pi - mod(pi - x, 2 pi)``."""
    t = math.pi - x
    return math.pi - (t - _TWO_PI * math.floor(t / _TWO_PI))


@njit(cache=True, inline="always")
def _ur_wrap_m(x):
    """``x`` wrapped to [-pi, pi), as ``mod(x + pi, 2 pi) - pi``."""
    t = x + math.pi
    return t - _TWO_PI * math.floor(t / _TWO_PI) - math.pi


@njit(cache=True, error_model="numpy")
def ur_raw(c, RM, T, q1_free, q6_free, Q, S):  # noqa: C901 - one straight-line derivation
    """Branches ``Q`` (N, 8, 6) and double-root sines ``S`` (N, 8) of the poses ``T`` (N, 4, 4)."""
    h10, h11, h12, n0, n1, n2 = c[0], c[1], c[2], c[3], c[4], c[5]
    h50, h51, h52, h60, h61, h62 = c[6], c[7], c[8], c[9], c[10], c[11]
    y0_, y1_, y2_ = c[12], c[13], c[14]  # ey
    p00, p01, p02, A20, A21, A22 = c[15], c[16], c[17], c[18], c[19], c[20]
    wt0, wt1, wt2, m60, m61, m62 = c[21], c[22], c[23], c[24], c[25], c[26]
    delta, C, A, B, Rr2, ux, uy = c[27], c[28], c[29], c[30], c[31], c[32], c[33]
    al_a, al_b, L1, L2, sg3, sg4 = c[34], c[35], c[36], c[37], c[38], c[39]
    # e1 = h1, e2 = -ey
    phi5 = math.atan2(B, A)
    sqR = math.sqrt(Rr2)
    ru = math.hypot(ux, uy)
    aux = math.atan2(uy, ux)
    LL = L1 * L1 + L2 * L2
    fold = abs(L1 - L2) / (L1 + L2)
    for i in range(T.shape[0]):
        R00, R01, R02 = T[i, 0, 0], T[i, 0, 1], T[i, 0, 2]
        R10, R11, R12 = T[i, 1, 0], T[i, 1, 1], T[i, 1, 2]
        R20, R21, R22 = T[i, 2, 0], T[i, 2, 1], T[i, 2, 2]
        # 1. shoulder
        W0_ = T[i, 0, 3] + R00 * wt0 + R01 * wt1 + R02 * wt2
        W1_ = T[i, 1, 3] + R10 * wt0 + R11 * wt1 + R12 * wt2
        W2_ = T[i, 2, 3] + R20 * wt0 + R21 * wt1 + R22 * wt2
        v0, v1, v2 = W0_ - p00, W1_ - p01, W2_ - p02
        vx = v0 * n0 + v1 * n1 + v2 * n2
        vy = v0 * y0_ + v1 * y1_ + v2 * y2_
        r = math.hypot(vx, vy)
        on_axis = r < 1e-12
        ratio = 0.0 if on_axis else delta / r
        ok1 = abs(ratio) <= 1.0 + UR_REACH_TOL
        ac1 = math.acos(min(1.0, max(-1.0, ratio)))
        phi = q1_free[i] if on_axis else math.atan2(vy, vx)
        sin1 = 0.0 if on_axis else math.sin(ac1)
        # axis 6 of the target in the base frame
        t60 = R00 * m60 + R01 * m61 + R02 * m62
        t61 = R10 * m60 + R11 * m61 + R12 * m62
        t62 = R20 * m60 + R21 * m61 + R22 * m62
        for s in range(2):
            q1 = phi if on_axis else (phi + ac1 if s == 0 else phi - ac1)
            c1, s1 = math.cos(q1), math.sin(q1)
            r0, r1, r2 = c1 * n0 + s1 * y0_, c1 * n1 + s1 * y1_, c1 * n2 + s1 * y2_  # R1 n
            # 2. wrist
            c5 = r0 * t60 + r1 * t61 + r2 * t62
            k0, k1, k2 = _ur_cross(r0, r1, r2, t60, t61, t62)
            sin2 = k0 * k0 + k1 * k1 + k2 * k2 - (1.0 - Rr2) + 2.0 * c5 * C - C * C
            x5 = (c5 - C) / sqR
            ac5 = math.atan2(math.sqrt(max(sin2, 0.0)), c5 - C)
            # y = RM^T-free form of step 3: y = R_M (R_T^T R1n)
            a0 = R00 * r0 + R10 * r1 + R20 * r2
            a1 = R01 * r0 + R11 * r1 + R21 * r2
            a2 = R02 * r0 + R12 * r1 + R22 * r2
            yv0 = RM[0, 0] * a0 + RM[0, 1] * a1 + RM[0, 2] * a2
            yv1 = RM[1, 0] * a0 + RM[1, 1] * a1 + RM[1, 2] * a2
            yv2 = RM[2, 0] * a0 + RM[2, 1] * a1 + RM[2, 2] * a2
            dy = yv0 * h60 + yv1 * h61 + yv2 * h62
            yp0, yp1, yp2 = yv0 - dy * h60, yv1 - dy * h61, yv2 - dy * h62
            nyp = math.sqrt(yp0 * yp0 + yp1 * yp1 + yp2 * yp2)
            # step 4 constants of this shoulder: E1^-1 W in the plane
            b0, b1, b2 = _ur_rot3(h10, h11, h12, c1, -s1, v0, v1, v2)
            wb0, wb1, wb2 = p00 + b0 - A20, p01 + b1 - A21, p02 + b2 - A22
            cx = wb0 * h10 + wb1 * h11 + wb2 * h12
            cy = -(wb0 * y0_ + wb1 * y1_ + wb2 * y2_)
            for w in range(2):
                q5 = phi5 + ac5 if w == 0 else phi5 - ac5
                cq5, sq5 = math.cos(q5), math.sin(q5)
                u0, u1, u2 = _ur_rot3(h50, h51, h52, cq5, -sq5, n0, n1, n2)  # R5^T n
                du = u0 * h60 + u1 * h61 + u2 * h62
                up0, up1, up2 = u0 - du * h60, u1 - du * h61, u2 - du * h62
                nup = math.sqrt(up0 * up0 + up1 * up1 + up2 * up2)
                x0, x1, x2 = _ur_cross(yp0, yp1, yp2, up0, up1, up2)
                sn = x0 * h60 + x1 * h61 + x2 * h62
                cs = yp0 * up0 + yp1 * up1 + yp2 * up2
                wsine = min(nyp, nup)
                wrist_sing = wsine < UR_WRIST_EXACT
                q6 = q6_free[i] if wrist_sing else math.atan2(sn, cs)
                g0, g1, g2 = _ur_rot3(h50, h51, h52, cq5, -sq5, h10, h11, h12)  # R5^T h1
                psi = 0.0
                k = 0.0
                tx = 0.0
                ty = 0.0
                for rep in range(2):
                    if rep == 1:
                        near = not wrist_sing
                        if abs(k) <= (1.0 if near else 1.0 + (UR_REACH_TOL if k > 0 else UR_REACH_TOL * fold)) \
                                or wsine >= UR_WRIST_NEAR:
                            break
                        rc = math.hypot(cx, cy)
                        if near:
                            D2 = (L1 + L2) ** 2 if k > 0 else (L1 - L2) ** 2
                        else:
                            D2 = LL
                        cos_t = (D2 - rc * rc - ru * ru) / max(2.0 * rc * ru, 1e-300)
                        base = math.atan2(cy, cx) - aux
                        a = math.acos(min(1.0, max(-1.0, cos_t)))
                        target = base + a
                        if near and abs(_ur_wrap_m(base - a - psi)) < abs(_ur_wrap_m(base + a - psi)):
                            target = base - a
                        s_dir = 1.0 if x5 > 0 else (-1.0 if x5 < 0 else 0.0)
                        dq6 = _ur_wrap_m(s_dir * (psi - target))
                        if near and abs(dq6) * wsine >= 1e-12:
                            break
                        q6 = q6 + dq6
                    z0, z1, z2 = _ur_rot3(h60, h61, h62, math.cos(q6), -math.sin(q6), g0, g1, g2)
                    # R_M^T z, then R_T, then R1^T
                    d0 = RM[0, 0] * z0 + RM[1, 0] * z1 + RM[2, 0] * z2
                    d1 = RM[0, 1] * z0 + RM[1, 1] * z1 + RM[2, 1] * z2
                    d2 = RM[0, 2] * z0 + RM[1, 2] * z1 + RM[2, 2] * z2
                    f0 = R00 * d0 + R01 * d1 + R02 * d2
                    f1 = R10 * d0 + R11 * d1 + R12 * d2
                    f2 = R20 * d0 + R21 * d1 + R22 * d2
                    e0, e1_, e2_ = _ur_rot3(h10, h11, h12, c1, -s1, f0, f1, f2)
                    psi = math.atan2(-(e0 * y0_ + e1_ * y1_ + e2_ * y2_), e0 * h10 + e1_ * h11 + e2_ * h12)
                    cp, sp = math.cos(psi), math.sin(psi)
                    tx = cx + cp * ux - sp * uy
                    ty = cy + sp * ux + cp * uy
                    k = (tx * tx + ty * ty - LL) / (2.0 * L1 * L2)
                ok = ok1 and abs(k) <= 1.0 + (UR_REACH_TOL if k > 0 else UR_REACH_TOL * fold)
                ac3 = math.acos(min(1.0, max(-1.0, k)))
                sine = min(sin1, math.sin(ac3), math.sin(ac5))
                at = math.atan2(ty, tx)
                for e in range(2):
                    j = 4 * s + 2 * e + w
                    S[i, j] = sine
                    if not ok:
                        for m in range(6):
                            Q[i, j, m] = np.nan
                        continue
                    th3 = al_a - al_b + (ac3 if e == 0 else -ac3)
                    gx = L1 * math.cos(al_a) + L2 * math.cos(al_b + th3)
                    gy = L1 * math.sin(al_a) + L2 * math.sin(al_b + th3)
                    th2 = at - math.atan2(gy, gx)
                    th4 = psi - th2 - th3
                    Q[i, j, 0] = _ur_wrap_pi(q1)
                    Q[i, j, 1] = _ur_wrap_pi(th2)
                    Q[i, j, 2] = _ur_wrap_pi(sg3 * th3)
                    Q[i, j, 3] = _ur_wrap_pi(sg4 * th4)
                    Q[i, j, 4] = _ur_wrap_pi(q5)
                    Q[i, j, 5] = _ur_wrap_pi(q6)


@njit(cache=True, error_model="numpy")
def ur_single(cf, ci, target, q1_free, q6_free, limits):
    """Every solution of one TCP ``target`` (4x4), compiled from end to end: the tool frame
    removed, the 8 branches of :func:`ur_raw`, then :func:`post_single` (slot order,
    windings, residuals, labels; the same returns).

    ``cf``: :func:`pack_constants` followed by :func:`kr16kin.ik.closed_form.ur.pack_single`; ``ci``: the former's.
    """
    u = CF_SIZE
    w = np.empty(16 + 48 + 8 + 2)
    T = w[0:16].reshape(1, 4, 4)
    Q = w[16:64].reshape(1, 8, 6)
    S = w[64:72].reshape(1, 8)
    free = w[72:74]
    free[0] = q1_free
    free[1] = q6_free
    _mat4(target, cf[u + 49:u + 65].reshape(4, 4), T[0])
    ur_raw(cf[u:u + 40], cf[u + 40:u + 49].reshape(3, 3), T, free[0:1], free[1:2], Q, S)
    v = np.empty(8, np.bool_)
    sg = np.empty(8, np.bool_)
    for i in range(8):
        v[i] = Q[0, i, 0] == Q[0, i, 0]  # not NaN
        sg[i] = S[0, i] < UR_SINGULAR_TOL
    return post_single(cf, ci, target, Q[0], v, sg, limits)
