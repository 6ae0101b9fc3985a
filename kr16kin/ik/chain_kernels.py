"""The robot's joint chain, compiled: FK with wrist points, residuals, and the one labelling rule.

Every compiled IK kernel (the closed forms of :mod:`kr16kin.ik.closed_form`, the Newton
refinement of :mod:`kr16kin.ik.refine`) and :func:`kr16kin.ik.result.label_branches` (which
every other solver's results go through) measure and label configurations with the
functions here, so that the same ``q`` gets the same residuals and the same
:class:`~kr16kin.ik.result.Branch` whichever solver found it.

Constants: one float vector of layout :data:`LABELS` per robot (:func:`chain_constants`):
the chain :data:`CHAIN` (per-joint tables ``W`` ``(6, 3, 10)`` = ``[A0 | A1 | A2 | placement
translation]`` with ``Rp Rot(a, q) = A0 + sin q A1 + cos q A2``, as in
:meth:`kr16kin.Robot.fk_batch`; unit axes in the joints' own frames; base-to-first-joint
``Tb``; last-joint-to-TCP ``F``, tool included), then the label geometry (``wrist``, the
wrist point in link-4 coordinates, ``forward``, the front direction in joint-1 coordinates,
and ``phi``, the stretched-arm A3 angle, of
:class:`kr16kin.ik.label_geometry._BranchGeometry`) and the tie tolerance ``TOL.label_tie``.

The closed forms measure their (up to 8) branches of a pose with :func:`residual_lanes`: the chain
arithmetic of :mod:`kr16kin.chain.kernel`, one SIMD lane per branch, walked from a target-rotated frame
so that the end frame is the residual itself; :func:`labels` (any number of rows) reads its wrist points
from it too, 8 rows at a time.

Trigonometry is :func:`sincos` (Cody-Waite reduction by pi/2 and fdlibm's kernel
polynomials: within 2.3e-16 of libm on |x| <= 10, three times faster) and :func:`atan2`
(fdlibm's polynomial, within 3 ulp of libm; the closed-form kernels read every angle with it).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..errors import KinematicsError
from ..jit import njit, per_robot
from ..tolerances import TOL
from .label_geometry import _geometry
from .layout import Layout

if TYPE_CHECKING:
    from ..chain.model import Arm as Robot

__all__ = ["CHAIN", "LABELS", "chain_constants", "sincos", "atan2", "atan2_lanes", "wrap", "residual", "rotation_gap", "residual_lanes", "LANE_WORK",
           "label_code", "labels"]

_TWO_PI = 2.0 * math.pi

CHAIN = Layout("chain", W=(6, 3, 10), axes=(6, 3), Tb=(4, 4), F=(4, 4))
LABELS = CHAIN.extend("labels", wrist=3, forward=3, phi=(), tol_label_tie=())
_C = LABELS.at

def chain_fields(robot: Robot) -> dict[str, NDArray[np.float64] | float]:
    """The :data:`LABELS` fields of ``robot`` (TCP with its tool frame; a chain of its 6
    independent joints: with mimic joints, :class:`~kr16kin.errors.KinematicsError`)."""
    if robot.joint_table.has_mimic:
        raise KinematicsError(f"{robot.name}: the compiled chain holds 6 joints; this chain has mimic joints")
    g = _geometry(robot)
    return {"W": robot.joint_table.rodrigues, "axes": robot.joint_axes, "Tb": robot.T_base_world,
            "F": robot.T_last_joint_tip @ robot.tool, "wrist": g.wrist, "forward": g.forward, "phi": g.phi,
            "tol_label_tie": TOL.label_tie}


@per_robot
def chain_constants(robot: Robot) -> NDArray[np.float64]:
    """The :data:`LABELS` vector of ``robot`` (computed once per robot, :func:`kr16kin.jit.per_robot`)."""
    return LABELS.pack(**chain_fields(robot))


@njit(cache=True, inline="always", error_model="numpy")
def sincos(x):
    """``(sin x, cos x)``: Cody-Waite reduction by pi/2 and fdlibm's kernel polynomials, the quadrant by
    selects (:func:`residual_lanes` calls it in loops the compiler turns into SIMD code)."""
    k = math.floor(x * 0.63661977236758134308 + 0.5)
    r = (x - k * 1.57079632673412561417) - k * 6.07710050650619224932e-11
    z = r * r
    s = r + r * z * (-1.66666666666666324348e-01 + z * (8.33333333332248946124e-03 + z * (
        -1.98412698298579493134e-04 + z * (2.75573137070700676789e-06 + z * (
            -2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))))
    c = 1.0 - 0.5 * z + z * z * (4.16666666666666019037e-02 + z * (-1.38888888888741095749e-03 + z * (
        2.48015872894767294178e-05 + z * (-2.75573143513906633035e-07 + z * (
            2.08757232129817482790e-09 - z * 1.13596475577881948265e-11)))))
    q = int(k) & 3  # the quadrant, chosen by selects (no branch: a loop of calls compiles to SIMD code)
    odd = (q & 1) != 0
    sn = c if odd else s
    cn = s if odd else c
    return (-sn if (q & 2) != 0 else sn), (-cn if ((q + 1) & 2) != 0 else cn)


@njit(cache=True, inline="always", error_model="numpy")
def atan2(y, x):
    """``atan2(y, x)`` of finite ``y, x`` [rad, in [-pi, pi]], within 3 ulp of libm (NaN in, NaN out).

    With ``num, den = min(|x|, |y|), max(|x|, |y|)``, ``z = num / den`` or, above
    ``tan(pi/8)``, ``z = (num - den) / (num + den)`` (then ``atan(num / den) = pi/4 + atan z``)
    lies in ``|z| <= tan(pi/8)``, and ``atan z`` is fdlibm's ``s_atan.c`` polynomial (valid
    for ``|z| < 7/16``); the octant is restored with split constants (``pi/4``, ``pi/2``,
    ``pi`` as high and low parts). One division and no branch (every choice is a select): a
    loop of calls over arrays compiles to SIMD code, which is how the closed-form kernels
    call it (:func:`atan2_lanes`). ``atan2(+-0, +-0)`` is libm's (0 or pi, signed as ``y``).
    """
    ax, ay = abs(x), abs(y)
    swap = ay > ax
    num, den = (ax, ay) if swap else (ay, ax)
    big = num > 0.41421356237309503 * den  # tan(pi/8)
    zn = num - den if big else num
    zd = num + den if big else den
    z = zn / (zd if zd != 0.0 else 1.0)  # both 0: 0
    z2 = z * z
    w = z2 * z2
    s1 = z2 * (3.33333333333329318027e-01 + w * (1.42857142725034663711e-01 + w * (9.09088713343650656196e-02 + w * (
        6.66107313738753120669e-02 + w * (4.97687799461593236017e-02 + w * 1.62858201153657823623e-02)))))
    s2 = w * (-1.99999999998764832476e-01 + w * (-1.11111104054623557880e-01 + w * (
        -7.69187620504482999495e-02 + w * (-5.83357013379057348645e-02 + w * -3.65315727442169155270e-02))))
    a = z - z * (s1 + s2)
    a = (7.85398163397448278999e-01 if big else 0.0) + (a + (3.06161699786838301793e-17 if big else 0.0))
    left = math.copysign(1.0, x) < 0.0  # x < 0 or x = -0
    # swap: pi/2 + a (left) or pi/2 - a; else pi - a (left) or a: hi + (+-a + lo), exact for the last
    hi = 1.57079632679489655800e+00 if swap else (3.14159265358979311600e+00 if left else 0.0)
    lo = 6.12323399573676603587e-17 if swap else (1.22464679914735317723e-16 if left else 0.0)
    a = hi + ((-a if swap != left else a) + lo) + ((x - x) + (y - y))  # + 0 (a >= +0), or NaN for a NaN argument
    return math.copysign(a, y)


@njit(cache=True, error_model="numpy")
def atan2_lanes(Y, X, out, n):
    """``out[i]`` := :func:`atan2` ``(Y[i], X[i])`` for ``i < n``: one loop without branches, which
    the compiler turns into SIMD code (four angles per instruction with AVX2)."""
    for i in range(n):
        out[i] = atan2(Y[i], X[i])


@njit(cache=True, inline="always", error_model="numpy")
def wrap(a):
    """``a`` wrapped to (-pi, pi], exactly (an angle already inside is returned as is)."""
    while a > math.pi:
        a -= _TWO_PI
    while a <= -math.pi:
        a += _TWO_PI
    return a


@njit(cache=True, error_model="numpy")
def rotation_gap(T, target):
    """The entries ``(m00, m11, m22, m01, m10, m02, m20, m12, m21)`` of ``M = R_target R^T``, the
    rotation from pose ``T`` to pose ``target`` (base frame): its angle is
    ``atan2(|v| / 2, (trace M - 1) / 2)``, ``v = (m21 - m12, m02 - m20, m10 - m01)`` being
    2 sin(angle) times its axis."""
    m00 = target[0, 0] * T[0, 0] + target[0, 1] * T[0, 1] + target[0, 2] * T[0, 2]
    m11 = target[1, 0] * T[1, 0] + target[1, 1] * T[1, 1] + target[1, 2] * T[1, 2]
    m22 = target[2, 0] * T[2, 0] + target[2, 1] * T[2, 1] + target[2, 2] * T[2, 2]
    m01 = target[0, 0] * T[1, 0] + target[0, 1] * T[1, 1] + target[0, 2] * T[1, 2]
    m10 = target[1, 0] * T[0, 0] + target[1, 1] * T[0, 1] + target[1, 2] * T[0, 2]
    m02 = target[0, 0] * T[2, 0] + target[0, 1] * T[2, 1] + target[0, 2] * T[2, 2]
    m20 = target[2, 0] * T[0, 0] + target[2, 1] * T[0, 1] + target[2, 2] * T[0, 2]
    m12 = target[1, 0] * T[2, 0] + target[1, 1] * T[2, 1] + target[1, 2] * T[2, 2]
    m21 = target[2, 0] * T[1, 0] + target[2, 1] * T[1, 1] + target[2, 2] * T[1, 2]
    return m00, m11, m22, m01, m10, m02, m20, m12, m21


@njit(cache=True, error_model="numpy")
def residual(T, target):
    """Position distance [m] and rotation angle [rad] between the poses ``T`` and ``target``."""
    dx, dy, dz = T[0, 3] - target[0, 3], T[1, 3] - target[1, 3], T[2, 3] - target[2, 3]
    m00, m11, m22, m01, m10, m02, m20, m12, m21 = rotation_gap(T, target)
    ax = math.sqrt((m21 - m12) ** 2 + (m02 - m20) ** 2 + (m10 - m01) ** 2)
    return math.sqrt(dx * dx + dy * dy + dz * dz), math.atan2(0.5 * ax, 0.5 * (m00 + m11 + m22 - 1.0))


@njit(cache=True, error_model="numpy")
def label_code(q, wx, wy, wz, fx, fy, fz, phi, tie):
    """``64 * status + turn`` of configuration ``q`` (6,) whose wrist point (joint-1 coordinates)
    is ``w``: the one labelling rule of :mod:`kr16kin.ik.result`.

    ``back``: ``w . forward < -tie``; ``up``: ``wrap(q3 - phi) >= -tie`` (or within ``tie`` of
    the folded arm at ``-pi``); ``flip``: ``wrap(q5) <= tie``; turn bit ``i``: ``q[i] < 0``.
    Values within ``tie`` (``TOL.label_tie``) of a boundary are ties, decided the same way by
    every solver.
    """
    back = wx * fx + wy * fy + wz * fz < -tie
    d = wrap(q[2] - phi)
    up = d >= -tie or d <= -math.pi + tie
    flip = wrap(q[4]) <= tie
    t = 0
    for j in range(6):
        if q[j] < 0:
            t |= 1 << j
    return 64 * (int(back) | (int(up) << 1) | (int(flip) << 2)) + t


#: Offsets of :func:`residual_lanes`' work array (:data:`LANE_WORK` floats: rows of 8 lanes, lane ``m`` of
#: row ``k`` at ``8 k + m``, one lane per finite row of ``Q``): the joints (6 rows), their sines and cosines (12:
#: joint ``j`` at rows ``_SC + 2 j``, ``_SC + 2 j + 1``), the frames (12), the joint-1 frames (12), residuals (2),
#: each lane's row (1).
_Q, _SC, _FR, _A1, _RES, _ROW = 0, 6, 18, 30, 42, 44
LANE_WORK = 8 * 45
_W0, _TB, _F = _C.W.start, _C.Tb.start, _C.F.start


@njit(cache=True, inline="always", error_model="numpy")
def _joint_lanes(c, i, work, n):
    """Lanes ``m < n`` of the frame rows ``_FR.._FR+11`` of ``work`` carried through joint ``i``, its sines and
    cosines read from rows ``_SC + 2 i``, ``_SC + 2 i + 1`` (:func:`kr16kin.chain.kernel.joint`'s arithmetic,
    term for term): one loop without branches over lanes of stride 8, which the compiler turns into SIMD
    code. In-line, called in a loop over the joints (one copy: six cost 14.7 s of compile CPU)."""
    w = _W0 + 30 * i
    tx, ty, tz = c[w + 9], c[w + 19], c[w + 29]
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = (c[w], c[w + 1], c[w + 2], c[w + 10], c[w + 11], c[w + 12],
                                                   c[w + 20], c[w + 21], c[w + 22])
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = (c[w + 3], c[w + 4], c[w + 5], c[w + 13], c[w + 14], c[w + 15],
                                                   c[w + 23], c[w + 24], c[w + 25])
    c00, c01, c02, c10, c11, c12, c20, c21, c22 = (c[w + 6], c[w + 7], c[w + 8], c[w + 16], c[w + 17], c[w + 18],
                                                   c[w + 26], c[w + 27], c[w + 28])
    o = 8 * _FR
    sc = 8 * (_SC + 2 * i)
    for m in range(n):
        s, co = work[sc + m], work[sc + 8 + m]
        r00, r01, r02 = work[o + m], work[o + 8 + m], work[o + 16 + m]
        r10, r11, r12 = work[o + 24 + m], work[o + 32 + m], work[o + 40 + m]
        r20, r21, r22 = work[o + 48 + m], work[o + 56 + m], work[o + 64 + m]
        px = work[o + 72 + m] + r00 * tx + r01 * ty + r02 * tz
        py = work[o + 80 + m] + r10 * tx + r11 * ty + r12 * tz
        pz = work[o + 88 + m] + r20 * tx + r21 * ty + r22 * tz
        m00, m01, m02 = a00 + s * b00 + co * c00, a01 + s * b01 + co * c01, a02 + s * b02 + co * c02
        m10, m11, m12 = a10 + s * b10 + co * c10, a11 + s * b11 + co * c11, a12 + s * b12 + co * c12
        m20, m21, m22 = a20 + s * b20 + co * c20, a21 + s * b21 + co * c21, a22 + s * b22 + co * c22
        work[o + m] = r00 * m00 + r01 * m10 + r02 * m20
        work[o + 8 + m] = r00 * m01 + r01 * m11 + r02 * m21
        work[o + 16 + m] = r00 * m02 + r01 * m12 + r02 * m22
        work[o + 24 + m] = r10 * m00 + r11 * m10 + r12 * m20
        work[o + 32 + m] = r10 * m01 + r11 * m11 + r12 * m21
        work[o + 40 + m] = r10 * m02 + r11 * m12 + r12 * m22
        work[o + 48 + m] = r20 * m00 + r21 * m10 + r22 * m20
        work[o + 56 + m] = r20 * m01 + r21 * m11 + r22 * m21
        work[o + 64 + m] = r20 * m02 + r21 * m12 + r22 * m22
        work[o + 72 + m], work[o + 80 + m], work[o + 88 + m] = px, py, pz


@njit(cache=True, error_model="numpy")
def residual_lanes(c, target, Q, n, res, w1, wrist, work):
    """``res[m]`` := position distance [m] and rotation angle [rad] between ``target`` and the TCP pose of
    ``Q[m]`` (``m < n <= 8``; NaN for a row whose first value is NaN) by the robot's chain (:data:`CHAIN`,
    :func:`_joint_lanes`), and with ``wrist`` ``w1[m]`` := its wrist point (where axis 5 passes nearest axis 4,
    fixed in link 4, in joint-1 coordinates; NaN rows left
    as they are); ``work``: :data:`LANE_WORK` floats.

    The chain is walked from the frame ``X Tb`` (``X = F_R R_target^T``, origin ``X (Tb_p - p_target)``), so
    that its end frame ``(R', p')`` holds the residuals directly: ``|p' + R' F_t| = |p_TCP - p_target|`` and
    the angle of ``R' = F_R R_target^T R_6`` is that of ``R_target^T R_TCP`` (conjugate by ``F_R``), read as
    ``atan2(|v| / 2, (trace R' - 1) / 2)`` (``v`` its skew part; :func:`atan2`, within 3 ulp of libm). One lane per
    finite row, padded to whole SIMD vectors of 4; each loop runs over lanes, the sines and cosines of every
    joint first (independent of each other, off the chain's dependency path). The lane loops index ``work``
    at offsets the compiler knows are non-negative (constant rows, views, or a lane or row masked ``& 7``): an index it cannot prove
    non-negative gets numba's wraparound select, and the loop stays scalar."""
    nl = 0
    for m in range(n):  # one lane per finite row, without a branch: every row written to the next lane, kept if finite
        lane = nl & 7  # nl <= m < n <= 8: the mask proves the index non-negative (no wraparound select)
        work[8 * _ROW + lane] = m
        for j in range(6):
            work[8 * (_Q + j) + lane] = Q[m, j]
        res[m, 0] = res[m, 1] = np.nan  # a finite row's are written at the end
        nl += Q[m, 0] == Q[m, 0]
    nw = (nl + 3) & ~3  # lanes in whole SIMD vectors of 4 (no scalar remainder loop)
    for m in range(nl, nw):  # the padding: finite, results unused
        for j in range(6):
            work[8 * (_Q + j) + (m & 7)] = 0.0
    for j in range(6):  # every joint's sines and cosines first
        qj, sj, cj = work[8 * (_Q + j):], work[8 * (_SC + 2 * j):], work[8 * (_SC + 2 * j + 1):]  # views
        for m in range(nw):
            sj[m], cj[m] = sincos(qj[m])
    t = target
    tb, f = c[_TB:_TB + 12], c[_F:_F + 12]
    dx, dy, dz = tb[3] - t[0, 3], tb[7] - t[1, 3], tb[11] - t[2, 3]
    for i in range(3):  # the start frame X Tb, X = F_R R_target^T: row i of X, then row i of the frame
        x0 = f[4 * i] * t[0, 0] + f[4 * i + 1] * t[0, 1] + f[4 * i + 2] * t[0, 2]
        x1 = f[4 * i] * t[1, 0] + f[4 * i + 1] * t[1, 1] + f[4 * i + 2] * t[1, 2]
        x2 = f[4 * i] * t[2, 0] + f[4 * i + 1] * t[2, 1] + f[4 * i + 2] * t[2, 2]
        for j in range(3):
            v = x0 * tb[j] + x1 * tb[4 + j] + x2 * tb[8 + j]
            for m in range(nw):
                work[8 * (_FR + 3 * i + j) + m] = v
        v = x0 * dx + x1 * dy + x2 * dz
        for m in range(nw):
            work[8 * (_FR + 9 + i) + m] = v
    for i in range(6):  # the chain, joint by joint (one in-line copy of _joint_lanes)
        _joint_lanes(c, i, work, nw)
        if i == 0 and wrist:  # the joint-1 frames
            for k in range(8 * 12):
                work[8 * _A1 + k] = work[8 * _FR + k]
        elif i == 3 and wrist:  # the wrist point (fixed in link 4), in joint-1 coordinates
            wx, wy, wz = c[_C.wrist][0], c[_C.wrist][1], c[_C.wrist][2]
            o, a1 = 8 * _FR, 8 * _A1
            for m in range(nl):
                ex = work[o + 72 + m] + (work[o + m] * wx + work[o + 8 + m] * wy + work[o + 16 + m] * wz) - work[a1 + 72 + m]
                ey = work[o + 80 + m] + (work[o + 24 + m] * wx + work[o + 32 + m] * wy + work[o + 40 + m] * wz) - work[a1 + 80 + m]
                ez = work[o + 88 + m] + (work[o + 48 + m] * wx + work[o + 56 + m] * wy + work[o + 64 + m] * wz) - work[a1 + 88 + m]
                r = int(work[8 * _ROW + m]) & 7  # a row < 8 (no wraparound select)
                w1[r, 0] = work[a1 + m] * ex + work[a1 + 24 + m] * ey + work[a1 + 48 + m] * ez
                w1[r, 1] = work[a1 + 8 + m] * ex + work[a1 + 32 + m] * ey + work[a1 + 56 + m] * ez
                w1[r, 2] = work[a1 + 16 + m] * ex + work[a1 + 40 + m] * ey + work[a1 + 64 + m] * ez
    ft0, ft1, ft2 = c[_F + 3], c[_F + 7], c[_F + 11]
    o = 8 * _FR
    for m in range(nw):
        r00, r01, r02 = work[o + m], work[o + 8 + m], work[o + 16 + m]
        r10, r11, r12 = work[o + 24 + m], work[o + 32 + m], work[o + 40 + m]
        r20, r21, r22 = work[o + 48 + m], work[o + 56 + m], work[o + 64 + m]
        ex = work[o + 72 + m] + r00 * ft0 + r01 * ft1 + r02 * ft2
        ey = work[o + 80 + m] + r10 * ft0 + r11 * ft1 + r12 * ft2
        ez = work[o + 88 + m] + r20 * ft0 + r21 * ft1 + r22 * ft2
        ax = math.sqrt((r21 - r12) ** 2 + (r02 - r20) ** 2 + (r10 - r01) ** 2)
        work[8 * _RES + m] = math.sqrt(ex * ex + ey * ey + ez * ez)
        work[8 * _RES + 8 + m] = atan2(0.5 * ax, 0.5 * (r00 + r11 + r22 - 1.0))
    for k in range(nl):
        m = int(work[8 * _ROW + k]) & 7
        res[m, 0], res[m, 1] = work[8 * _RES + k], work[8 * _RES + 8 + k]


@njit(cache=True, error_model="numpy")
def labels(c, Q, codes):
    """``codes[k]`` := :func:`label_code` of ``Q[k]`` (``(K, 6)``), the wrist points by :func:`residual_lanes`
    (8 rows at a time: the closed forms' kernel, so that a workload compiles one chain walk, not two)."""
    n = Q.shape[0]
    w = np.empty(LANE_WORK + 16 + 48 + 24 + 16)  # the lanes' work, residuals (unused), rows, wrist points, target
    lanes = w[0:LANE_WORK]
    res = w[LANE_WORK:LANE_WORK + 16].reshape(8, 2)
    rows = w[LANE_WORK + 16:LANE_WORK + 64].reshape(8, 6)
    w1 = w[LANE_WORK + 64:LANE_WORK + 88].reshape(8, 3)
    eye = w[LANE_WORK + 88:LANE_WORK + 104].reshape(4, 4)
    for r in range(4):
        for k in range(4):
            eye[r, k] = 1.0 if r == k else 0.0
    f = c[_C.forward]
    for k0 in range(0, n, 8):
        m = min(8, n - k0)
        for k in range(m):
            for j in range(6):
                rows[k, j] = Q[k0 + k, j]
            w1[k, 0] = w1[k, 1] = w1[k, 2] = np.nan  # a NaN row's (residual_lanes leaves it)
        residual_lanes(c, eye, rows, m, res, w1, True, lanes)
        for k in range(m):
            codes[k0 + k] = label_code(Q[k0 + k], w1[k, 0], w1[k, 1], w1[k, 2], f[0], f[1], f[2], c[_C.phi],
                                       c[_C.tol_label_tie])
