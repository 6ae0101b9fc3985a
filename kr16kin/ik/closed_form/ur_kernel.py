"""Compiled kernels of the UR family: the inverse of :func:`kr16kin.ik.closed_form.ur.inverse`
pose by pose in scalar code, and its single-pose and batched entries.

* :func:`raw`: the 8 raw branches of one tip-link pose (base frame), the steps of :mod:`.ur`;
* :func:`single`: one TCP target -> :func:`kernels.post_single <.kernels.post_single>`;
* :func:`batch`: ``(N, 4, 4)`` TCP targets -> 8 slots each; ``valid`` = exists and reproduces
  the target: each slot's residuals measured by :func:`residuals`, the UR model's own forward
  kinematics at the slot's joint values, which check 8 of :mod:`.detect` proved equal to the
  robot's FK to ``TOL.family_fk`` at load (as the OPW kernel does): A1, ``psi`` (A2 + A3 + A4),
  A5 and A6 by the cosines and sines the derivation found for them, A2 and A3 by fresh ones of
  the stored values; a slot clipped onto a limit is evaluated afresh;
* :func:`single_snapped`, :func:`batch_snapped`: the same for a snapped family, every branch
  refined and measured on the robot's chain (kernels of their own: an exact family's compile no
  Newton refinement).

Constants: one vector of layout :data:`LAYOUT`, :data:`.kernels.COMMON` plus what
:func:`kr16kin.ik.closed_form.ur.kernel_fields` derives from the parameters before the pose
loop (named as there).
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from . import kernels as K

__all__ = ["LAYOUT", "raw", "single", "single_snapped", "batch", "batch_snapped"]

LAYOUT = K.COMMON.extend("ur", h1=3, n=3, h5=3, h6=3, ey=3, p1=3, p2=3, w_tip=3, h6_tip=3, RM=(3, 3), delta=(),
                         C=(), R2=(), ux=(), uy=(), al_a=(), al_b=(), L1=(), L2=(), sg3=(), sg4=(),
                         phi5=(), sqR=(), ru=(), aux=(), LL=(), fold=(), g_a=2,
                         cs5=2, B=(3, 3), BRM=(3, 3), h5_b=3, h6_b=3, d12_b=3, d23=3, d34=3, d4w_b=3,
                         tip_w_b=3)
_L = LAYOUT.at


@njit(cache=True, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, inline="always")
def _rot3(h0, h1, h2, c, s, x0, x1, x2):
    """Rotate ``x`` about the unit axis ``h`` by the angle of cosine ``c``, sine ``s`` (Rodrigues)."""
    k0, k1, k2 = _cross(h0, h1, h2, x0, x1, x2)
    d = (h0 * x0 + h1 * x1 + h2 * x2) * (1.0 - c)
    return x0 * c + k0 * s + h0 * d, x1 * c + k1 * s + h1 * d, x2 * c + k2 * s + h2 * d


@njit(cache=True, inline="always")
def _wrap_m(x):
    """``x`` wrapped to [-pi, pi), as ``mod(x + pi, 2 pi) - pi``."""
    t = x + math.pi
    return t - 2.0 * math.pi * math.floor(t / (2.0 * math.pi)) - math.pi


@njit(cache=True, error_model="numpy")
def raw(c, T, q1_free, q6_free, Q, valid, sing):
    """The 8 raw branches of one tip-link pose ``T`` (4x4, base frame) into ``Q`` (8, 6)."""
    _raw(c, T, q1_free, q6_free, Q, valid, sing, Q, False)  # no trig: its array unused


@njit(cache=True, error_model="numpy")
def _raw(c, T, q1_free, q6_free, Q, valid, sing, trig, want_trig):  # noqa: C901 - one straight-line derivation
    """:func:`raw`; with ``want_trig``, also ``trig[:, 2 s + w]`` (``(TRIG, 4)``) := the cosines and
    sines the derivation of shoulder ``s``, wrist ``w`` took of its angles: ``c1, s1`` (A1),
    ``cp, sp`` (``psi = q2 + sigma3 q3 + sigma4 q4``), ``c5, s5``, ``c6, s6`` (:func:`residuals`)."""
    h10, h11, h12 = c[_L.h1][0], c[_L.h1][1], c[_L.h1][2]
    n0, n1, n2 = c[_L.n][0], c[_L.n][1], c[_L.n][2]
    h50, h51, h52 = c[_L.h5][0], c[_L.h5][1], c[_L.h5][2]
    h60, h61, h62 = c[_L.h6][0], c[_L.h6][1], c[_L.h6][2]
    y0_, y1_, y2_ = c[_L.ey][0], c[_L.ey][1], c[_L.ey][2]
    p00, p01, p02 = c[_L.p1][0], c[_L.p1][1], c[_L.p1][2]
    A20, A21, A22 = c[_L.p2][0], c[_L.p2][1], c[_L.p2][2]
    wt0, wt1, wt2 = c[_L.w_tip][0], c[_L.w_tip][1], c[_L.w_tip][2]
    m60, m61, m62 = c[_L.h6_tip][0], c[_L.h6_tip][1], c[_L.h6_tip][2]
    RM = c[_L.RM].reshape(3, 3)
    delta, C, Rr2, ux, uy = c[_L.delta], c[_L.C], c[_L.R2], c[_L.ux], c[_L.uy]
    al_a, al_b, L1, L2, sg3, sg4 = c[_L.al_a], c[_L.al_b], c[_L.L1], c[_L.L2], c[_L.sg3], c[_L.sg4]
    reach, singular, exact = c[_L.tol_reach], c[_L.tol_singular], c[_L.tol_exact]
    w_exact, w_near = c[_L.tol_ur_wrist_exact], c[_L.tol_ur_wrist_near]
    dmax = 1.0 - c[_L.tol_snap_seed] * c[_L.refined]  # a snapped model: double roots kept apart
    phi5, sqR, ru, aux, LL, fold = c[_L.phi5], c[_L.sqR], c[_L.ru], c[_L.aux], c[_L.LL], c[_L.fold]
    ga0, ga1 = c[_L.g_a][0], c[_L.g_a][1]  # L1 (cos, sin)(al_a)
    ca, sa = ga0 / L1, ga1 / L1
    cf5, sf5 = c[_L.cs5][0], c[_L.cs5][1]  # (cos, sin)(phi5)
    R00, R01, R02 = T[0, 0], T[0, 1], T[0, 2]
    R10, R11, R12 = T[1, 0], T[1, 1], T[1, 2]
    R20, R21, R22 = T[2, 0], T[2, 1], T[2, 2]
    # 1. shoulder
    W0_ = T[0, 3] + R00 * wt0 + R01 * wt1 + R02 * wt2
    W1_ = T[1, 3] + R10 * wt0 + R11 * wt1 + R12 * wt2
    W2_ = T[2, 3] + R20 * wt0 + R21 * wt1 + R22 * wt2
    v0, v1, v2 = W0_ - p00, W1_ - p01, W2_ - p02
    vx = v0 * n0 + v1 * n1 + v2 * n2
    vy = v0 * y0_ + v1 * y1_ + v2 * y2_
    r = math.sqrt(vx * vx + vy * vy)
    on_axis = r < exact
    ratio = 0.0 if on_axis else delta / r
    ok1 = abs(ratio) <= 1.0 + reach
    r1 = min(dmax, max(-dmax, ratio))
    if (1.0 - r1) * (1.0 + r1) < c[_L.tol_double_root] ** 2:  # a double root: one solution
        r1 = 1.0 if r1 > 0.0 else -1.0
    ac1 = K.atan2(math.sqrt((1.0 - r1) * (1.0 + r1)), r1)  # acos r1
    phi = q1_free if on_axis else K.atan2(vy, vx)
    sin1 = 0.0 if on_axis else math.sqrt((1.0 - r1) * (1.0 + r1))  # sin(acos r1)
    # the cosines and sines of the angles below by their arguments (no new trigonometry)
    if on_axis:  # q1 = phi = q1_free: cos, sin(phi +- ac1) below with ac1 = 0
        sphi, cphi = K.sincos(q1_free)
        cr1 = 1.0
    else:
        cphi, sphi = vx / r, vy / r
        cr1 = r1
    # axis 6 of the target in the base frame
    t60 = R00 * m60 + R01 * m61 + R02 * m62
    t61 = R10 * m60 + R11 * m61 + R12 * m62
    t62 = R20 * m60 + R21 * m61 + R22 * m62
    for s in range(2):
        q1 = phi if on_axis else (phi + ac1 if s == 0 else phi - ac1)
        sg = 1.0 if s == 0 else -1.0
        c1, s1 = cphi * cr1 - sg * sphi * sin1, sphi * cr1 + sg * cphi * sin1  # cos, sin(phi +- ac1)
        r0, r1, r2 = c1 * n0 + s1 * y0_, c1 * n1 + s1 * y1_, c1 * n2 + s1 * y2_  # R1 n
        # 2. wrist
        c5 = r0 * t60 + r1 * t61 + r2 * t62
        k0, k1, k2 = _cross(r0, r1, r2, t60, t61, t62)
        sin2 = k0 * k0 + k1 * k1 + k2 * k2 - (1.0 - Rr2) + 2.0 * c5 * C - C * C
        x5 = (c5 - C) / sqR
        sn5 = math.sqrt(max(sin2, 0.0))
        ac5 = K.atan2(sn5, c5 - C)
        h5n = math.sqrt(sn5 * sn5 + (c5 - C) * (c5 - C))
        sin5 = sn5 / h5n if sn5 > 0.0 else 0.0  # sin(ac5)
        cos5 = (c5 - C) / h5n if h5n > 0.0 else 1.0  # cos(ac5)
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
        b0, b1, b2 = _rot3(h10, h11, h12, c1, -s1, v0, v1, v2)
        wb0, wb1, wb2 = p00 + b0 - A20, p01 + b1 - A21, p02 + b2 - A22
        cx = wb0 * h10 + wb1 * h11 + wb2 * h12
        cy = -(wb0 * y0_ + wb1 * y1_ + wb2 * y2_)
        for w in range(2):
            q5 = phi5 + ac5 if w == 0 else phi5 - ac5
            sg = 1.0 if w == 0 else -1.0
            cq5, sq5 = cf5 * cos5 - sg * sf5 * sin5, sf5 * cos5 + sg * cf5 * sin5  # cos, sin(phi5 +- ac5)
            u0, u1, u2 = _rot3(h50, h51, h52, cq5, -sq5, n0, n1, n2)  # R5^T n
            du = u0 * h60 + u1 * h61 + u2 * h62
            up0, up1, up2 = u0 - du * h60, u1 - du * h61, u2 - du * h62
            nup = math.sqrt(up0 * up0 + up1 * up1 + up2 * up2)
            x0, x1, x2 = _cross(yp0, yp1, yp2, up0, up1, up2)
            sn = x0 * h60 + x1 * h61 + x2 * h62
            cs = yp0 * up0 + yp1 * up1 + yp2 * up2
            wsine = min(nyp, nup)
            wrist_sing = wsine < w_exact
            q6 = q6_free if wrist_sing else K.atan2(sn, cs)
            if wrist_sing:
                sq6, cq6 = K.sincos(q6)
            else:
                h6n = math.sqrt(sn * sn + cs * cs)  # > 0: yp, up both nonzero, perpendicular to axis 6
                cq6, sq6 = cs / h6n, sn / h6n
            g0, g1, g2 = _rot3(h50, h51, h52, cq5, -sq5, h10, h11, h12)  # R5^T h1
            psi = 0.0
            k = 0.0
            tx = 0.0
            ty = 0.0
            sp = cp = 0.0
            for rep in range(2):
                if rep == 1:
                    near = not wrist_sing
                    if abs(k) <= (1.0 if near else 1.0 + (reach if k > 0 else reach * fold)) \
                            or wsine >= w_near:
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
                    if near and abs(_wrap_m(base - a - psi)) < abs(_wrap_m(base + a - psi)):
                        target = base - a
                    s_dir = 1.0 if x5 > 0 else (-1.0 if x5 < 0 else 0.0)
                    dq6 = _wrap_m(s_dir * (psi - target))
                    if near and abs(dq6) * wsine >= 1e-12:
                        break
                    q6 = q6 + dq6
                    sq6, cq6 = K.sincos(q6)
                z0, z1, z2 = _rot3(h60, h61, h62, cq6, -sq6, g0, g1, g2)
                # R_M^T z, then R_T, then R1^T
                d0 = RM[0, 0] * z0 + RM[1, 0] * z1 + RM[2, 0] * z2
                d1 = RM[0, 1] * z0 + RM[1, 1] * z1 + RM[2, 1] * z2
                d2 = RM[0, 2] * z0 + RM[1, 2] * z1 + RM[2, 2] * z2
                f0 = R00 * d0 + R01 * d1 + R02 * d2
                f1 = R10 * d0 + R11 * d1 + R12 * d2
                f2 = R20 * d0 + R21 * d1 + R22 * d2
                e0, e1_, e2_ = _rot3(h10, h11, h12, c1, -s1, f0, f1, f2)
                ey_, ex_ = -(e0 * y0_ + e1_ * y1_ + e2_ * y2_), e0 * h10 + e1_ * h11 + e2_ * h12
                psi = K.atan2(ey_, ex_)
                hp = math.sqrt(ex_ * ex_ + ey_ * ey_)
                if hp > 0.0:
                    cp, sp = ex_ / hp, ey_ / hp
                else:
                    sp, cp = K.sincos(psi)
                tx = cx + cp * ux - sp * uy
                ty = cy + sp * ux + cp * uy
                k = (tx * tx + ty * ty - LL) / (2.0 * L1 * L2)
            if want_trig:
                b = 2 * s + w
                trig[0, b], trig[1, b], trig[2, b], trig[3, b] = c1, s1, cp, sp
                trig[4, b], trig[5, b], trig[6, b], trig[7, b] = cq5, sq5, cq6, sq6
            ok = ok1 and abs(k) <= 1.0 + (reach if k > 0 else reach * fold)
            k3 = min(dmax, max(-dmax, k))
            if (1.0 - k3) * (1.0 + k3) < c[_L.tol_double_root] ** 2:  # stretched or folded: one solution
                k3 = 1.0 if k3 > 0.0 else -1.0
            sin3 = math.sqrt((1.0 - k3) * (1.0 + k3))  # sin(ac3)
            ac3 = K.atan2(sin3, k3)  # acos k3
            sine = min(sin1, sin3, sin5)
            for e in range(2):
                j = 4 * s + 2 * e + w
                sing[j] = ok and sine < singular
                valid[j] = ok
                if not ok:
                    for m in range(6):
                        Q[j, m] = np.nan
                    continue
                th3 = al_a - al_b + (ac3 if e == 0 else -ac3)
                sg = 1.0 if e == 0 else -1.0
                cb3, sb3 = ca * k3 - sg * sa * sin3, sa * k3 + sg * ca * sin3  # cos, sin(al_b + th3 = al_a +- ac3)
                gx, gy = ga0 + L2 * cb3, ga1 + L2 * sb3
                th2 = K.atan2(gx * ty - gy * tx, gx * tx + gy * ty)  # the angle from g to t: atan2(t) - atan2(g)
                th4 = psi - th2 - th3
                Q[j, 0] = K.wrap(q1)
                Q[j, 1] = K.wrap(th2)
                Q[j, 2] = K.wrap(sg3 * th3)
                Q[j, 3] = K.wrap(sg4 * th4)
                Q[j, 4] = K.wrap(q5)
                Q[j, 5] = K.wrap(q6)


@njit(cache=True, error_model="numpy")
def _branches(c, target, q1_free, q6_free):
    """:func:`raw` of one TCP ``target`` (4x4): ``R`` (8, 6), exists (8,), singular (8,)."""
    w = np.empty(80)
    T = w[0:16].reshape(4, 4)
    tmp = w[16:32].reshape(4, 4)
    R = w[32:80].reshape(8, 6)
    b = np.empty(16, np.bool_)
    v, sg = b[0:8], b[8:16]
    K.family_frame(c, target, T, tmp)
    _raw(c, T, q1_free, q6_free, R, v, sg, R, False)  # no trig: its array unused
    return R, v, sg


@njit(cache=True, error_model="numpy")
def single(c, target, q1_free, q6_free, limits, validate, out):
    """Every solution of one TCP ``target`` (4x4) of an exact model into ``out``: the returns of
    :func:`.kernels.post_single` (the target copied into ``out`` and, with ``validate``, checked first: :func:`.kernels.take_target`)."""
    T, ok = K.take_target(target, out, validate)
    if not ok:
        return K.INVALID_TARGET
    R, v, sg = _branches(c, T, q1_free, q6_free)
    return K.post_single(c, T, R, v, sg, limits, 0, 0.0, 0.0, out)


@njit(cache=True, error_model="numpy")
def single_snapped(c, target, q1_free, q6_free, limits, validate, out):
    """:func:`single` of a snapped model: every branch refined on the robot's chain first
    (:func:`.kernels.refine_raw`; a kernel of its own, so that an exact model compiles no Newton step)."""
    T, ok = K.take_target(target, out, validate)
    if not ok:
        return K.INVALID_TARGET
    R, v, sg = _branches(c, T, q1_free, q6_free)
    n_bad, bad_pos, bad_ori = K.refine_raw(c, T, R, v)
    return K.post_single(c, T, R, v, sg, limits, n_bad, bad_pos, bad_ori, out)


#: Rows of :func:`_raw`'s ``trig`` (one column per shoulder and wrist branch ``2 s + w``).
TRIG = 8
#: Rows of :func:`residuals`' per-branch scratch: the rotation residual, ``base`` (3), ``c1, s1``
#: (:func:`_branch_pose`).
ARM = 6


@njit(cache=True, inline="always", error_model="numpy")
def _branch_pose(c, g, wt, c1, s1, cp, sp, c5, s5, c6, s6):
    """What the UR model's forward kinematics at A1 ``(c1, s1)``, ``psi`` ``(cp, sp)``, A5, A6 (cosines
    and sines) shares between both elbows, in the frame ``B = (e1, e2, n)`` of the parallel axes
    (``e1 = h1``: A1 and ``psi`` turn about its x and z axes): the rotation residual [rad] against the
    target (``g`` = ``B F R_M^T B^T``, 9 entries, ``F`` the target's end-frame rotation), ``base``
    (3) and ``c1, s1``, with which the TCP of joint values ``th2``, ``th23 = th2 + sigma3 q3`` is
    ``p1 + B^T (base + R1 (x, y, z))``, ``(x, y, z)`` = ``Rn(th2) d23 + Rn(th23) d34``.

    The model: ``R = R1 Rn(psi) R5 R6`` (rotations about the joint axes), the wrist point
    ``W = p1 + R1 (d12 + Rn(th2) d23 + Rn(th23) d34 + Rn(psi) d4w)`` (axes 5 and 6 meet at it), the TCP
    ``W + R wt`` (``wt``: the TCP from ``W0`` at q = 0, in ``B``); the rotation residual is the angle
    of ``R^T F R_M^T``, similar to ``(R R_M)^T F``."""
    b5, b6 = c[_L.h5_b], c[_L.h6_b]
    h50, h51, h52 = b5[0], b5[1], b5[2]
    h60, h61, h62 = b6[0], b6[1], b6[2]
    # rotation: X = R6^T R5^T Rn^T R1^T G, column by column
    tr = 0.0
    x0 = x1 = x2 = 0.0
    for j in range(3):
        a0, a1, a2 = g[j], g[3 + j], g[6 + j]
        a1, a2 = c1 * a1 + s1 * a2, c1 * a2 - s1 * a1  # R1^T: about x
        a0, a1 = cp * a0 + sp * a1, cp * a1 - sp * a0  # Rn^T: about z
        a0, a1, a2 = _rot3(h50, h51, h52, c5, -s5, a0, a1, a2)
        a0, a1, a2 = _rot3(h60, h61, h62, c6, -s6, a0, a1, a2)
        if j == 0:  # column 0: X00, X10, X20
            tr += a0
            x1 -= a2  # X02 - X20
            x2 += a1  # X10 - X01
        elif j == 1:
            tr += a1
            x0 += a2  # X21 - X12
            x2 -= a0
        else:
            tr += a2
            x0 -= a1
            x1 += a0
    ang = K.atan2(0.5 * math.sqrt(x0 * x0 + x1 * x1 + x2 * x2), 0.5 * (tr - 1.0))
    # position: base = R1 (d12 + Rn(psi) (d4w + R5 R6 wt))
    a0, a1, a2 = _rot3(h60, h61, h62, c6, s6, wt[0], wt[1], wt[2])
    a0, a1, a2 = _rot3(h50, h51, h52, c5, s5, a0, a1, a2)
    d4w, d12 = c[_L.d4w_b], c[_L.d12_b]
    a0, a1, a2 = a0 + d4w[0], a1 + d4w[1], a2 + d4w[2]
    a0, a1 = cp * a0 - sp * a1 + d12[0], sp * a0 + cp * a1 + d12[1]
    a2 = a2 + d12[2]
    return ang, a0, c1 * a1 - s1 * a2, s1 * a1 + c1 * a2, c1, s1


@njit(cache=True, inline="always", error_model="numpy")
def _slot_position(c, arm, b, P, th2, th23):
    """Position residual [m] of joint values ``th2``, ``th23`` on branch ``arm[:, b]`` (:func:`_branch_pose`)
    against the target's TCP ``P`` (in ``B``, from ``p1``), from fresh sines and cosines of both."""
    s2, c2 = K.sincos(th2)
    s23, c23 = K.sincos(th23)
    d23, d34 = c[_L.d23], c[_L.d34]
    x = d23[0] * c2 - d23[1] * s2 + d34[0] * c23 - d34[1] * s23
    y = d23[0] * s2 + d23[1] * c2 + d34[0] * s23 + d34[1] * c23
    z = d23[2] + d34[2]
    c1, s1 = arm[4, b], arm[5, b]
    dx = arm[1, b] + x - P[0]
    dy = arm[2, b] + c1 * y - s1 * z - P[1]
    dz = arm[3, b] + s1 * y + c1 * z - P[2]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, inline="always", error_model="numpy")
def _store_arm(arm, b, r):
    """``arm[:, b]`` := the returns ``r`` of :func:`_branch_pose` (constant indices: no switch over ``k``)."""
    arm[0, b], arm[1, b], arm[2, b], arm[3, b], arm[4, b], arm[5, b] = r[0], r[1], r[2], r[3], r[4], r[5]


@njit(cache=True, error_model="numpy")
def _fresh_residual(c, g, wt, P, Qn, i, arm):
    """Both residuals of slot ``i`` of ``Qn`` from fresh sines and cosines of every joint value (a slot
    clipped onto a limit); ``arm[:, 4]``: scratch."""
    q = Qn[i]
    sg3, sg4 = c[_L.sg3], c[_L.sg4]
    s1, c1 = K.sincos(q[0])
    sp, cp = K.sincos(q[1] + sg3 * q[2] + sg4 * q[3])
    s5, c5 = K.sincos(q[4])
    s6, c6 = K.sincos(q[5])
    _store_arm(arm, 4, _branch_pose(c, g, wt, c1, s1, cp, sp, c5, s5, c6, s6))
    return _slot_position(c, arm, 4, P, q[1], q[1] + sg3 * q[2]), arm[0, 4]


@njit(cache=True, inline="always", error_model="numpy")
def residuals(c, Tt, Tf, Qn, trig, clipped, res, arm, g, wt, branch, P):
    """``res[i]`` := TCP position [m] and rotation [rad] residuals of slot ``i`` of ``Qn`` (8, 6) by the
    UR model's forward kinematics (:func:`_branch_pose`) at its joint values; ``Tt`` = ``pre @ target``,
    ``Tf`` its end frame, ``wt`` the TCP from the wrist point at q = 0; NaN rows give NaN. ``arm``
    (:data:`ARM`, 5), ``g`` (9) and ``P`` (3): scratch; ``wt`` and the model's vectors in the frame
    ``B`` of :func:`_branch_pose`; ``branch[i]``: the shoulder and wrist branch ``2 s + w``
    of slot ``i``.

    A slot that :func:`.kernels.store_batch` did not clip holds its branch's derived angles up to
    whole turns: A1, ``psi``, A5 and A6 enter by the cosines and sines the derivation took of them
    (``trig``, :func:`_raw`; both elbows of a shoulder and wrist branch share them), A2 and A3 by
    fresh ones of the stored values. A clipped slot is measured from fresh sines and cosines of all
    its stored values (:func:`_fresh_residual`). The loops over branches and slots have run-time
    trip counts and no branches (a loop of a known 4 trips is unrolled before it can be vectorised):
    the compiler turns them into SIMD code."""
    B, BRM, p1 = c[_L.B], c[_L.BRM], c[_L.p1]
    for r in range(3):  # P = B (TCP - p1); g = (B F) (B R_M)^T
        P[r] = B[3 * r] * (Tt[0, 3] - p1[0]) + B[3 * r + 1] * (Tt[1, 3] - p1[1]) + B[3 * r + 2] * (Tt[2, 3] - p1[2])
        f0 = B[3 * r] * Tf[0, 0] + B[3 * r + 1] * Tf[1, 0] + B[3 * r + 2] * Tf[2, 0]
        f1 = B[3 * r] * Tf[0, 1] + B[3 * r + 1] * Tf[1, 1] + B[3 * r + 2] * Tf[2, 1]
        f2 = B[3 * r] * Tf[0, 2] + B[3 * r + 1] * Tf[1, 2] + B[3 * r + 2] * Tf[2, 2]
        for j in range(3):
            g[3 * r + j] = f0 * BRM[3 * j] + f1 * BRM[3 * j + 1] + f2 * BRM[3 * j + 2]
    for b in range(Qn.shape[0] // 2):  # the 4 shoulder and wrist branches
        _store_arm(arm, b, _branch_pose(c, g, wt, trig[0, b], trig[1, b], trig[2, b], trig[3, b], trig[4, b],
                                        trig[5, b], trig[6, b], trig[7, b]))
    sg3 = c[_L.sg3]
    for i in range(Qn.shape[0]):  # every slot; a missing one (NaN) measured at 0, set below
        q2, q3 = Qn[i, 1], Qn[i, 2]
        th2 = q2 if q2 == q2 else 0.0
        th23 = th2 + sg3 * (q3 if q3 == q3 else 0.0)
        b = branch[i]
        res[i, 0] = _slot_position(c, arm, b, P, th2, th23)
        res[i, 1] = arm[0, b]
    for i in range(8):
        if Qn[i, 0] != Qn[i, 0]:
            res[i, 0] = res[i, 1] = np.nan
        elif clipped[i]:  # rare: a call (not inlined into the pose loop)
            res[i, 0], res[i, 1] = _fresh_residual(c, g, wt, P, Qn, i, arm)


@njit(cache=True, nogil=True, error_model="numpy")
def batch(c, targets, limits, Q, valid, inl, sing, pos, ori):
    """All 8 slots of each of ``targets`` (N, 4, 4) of an exact model into ``Q`` (N, 8, 6), the masks and
    residuals (N, 8), measured by the model's own forward kinematics (:func:`residuals`; check 8 proved it
    equal to the robot's FK to ``TOL.family_fk`` at load)."""
    Tf, Tt, R, res, v, sg, clipped = K.batch_scratch()
    pre, post = c[_L.pre].reshape(4, 4), c[_L.post].reshape(4, 4)
    trig = np.empty((TRIG, 4))
    arm = np.empty((ARM, 5))
    g = np.empty(9)
    BRM, tw, te = c[_L.BRM], c[_L.tip_w_b], c[_L.tcp_end]
    wt = np.empty(3)  # the TCP from the wrist point at q = 0, in B
    P = np.empty(3)
    branch = np.empty(8, np.int64)
    for i in range(8):
        o = int(c[_L.order][i])
        branch[i] = 2 * (o >> 2) + (o & 1)
    for r in range(3):
        wt[r] = tw[r] + BRM[3 * r] * te[0] + BRM[3 * r + 1] * te[1] + BRM[3 * r + 2] * te[2]
    for n in range(targets.shape[0]):
        K.mat4(pre, targets[n], Tt)
        K.mat4(Tt, post, Tf)
        _raw(c, Tf, 0.0, 0.0, R, v, sg, trig, True)
        K.store_batch(c, n, R, v, sg, limits, Q, inl, sing, clipped)
        residuals(c, Tt, Tf, Q[n], trig, clipped, res, arm, g, wt, branch, P)
        K.finish_batch(c, n, res, Q, valid, inl, pos, ori)


@njit(cache=True, nogil=True, error_model="numpy")
def batch_snapped(c, targets, limits, Q, valid, inl, sing, pos, ori):
    """:func:`batch` of a snapped model: each branch refined and measured on the robot's chain
    (:func:`.kernels.chain_residuals`)."""
    Tf, Tt, R, res, v, sg, clipped = K.batch_scratch()
    pre, post = c[_L.pre].reshape(4, 4), c[_L.post].reshape(4, 4)
    for n in range(targets.shape[0]):
        K.mat4(pre, targets[n], Tt)
        K.mat4(Tt, post, Tf)
        _raw(c, Tf, 0.0, 0.0, R, v, sg, R, False)  # no trig: its array unused
        K.refine_raw(c, targets[n], R, v)
        K.store_batch(c, n, R, v, sg, limits, Q, inl, sing, clipped)
        K.chain_residuals(c, targets[n], Q[n], res)
        K.finish_batch(c, n, res, Q, valid, inl, pos, ori)
