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

Trigonometry is :func:`sincos` (Cody-Waite reduction by pi/2 and fdlibm's kernel
polynomials: within 2.3e-16 of libm on |x| <= 10, three times faster) and :func:`atan2`
(fdlibm's polynomial, within 3 ulp of libm; the closed-form kernels read every angle with it).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..chain import kernel as ck
from ..errors import KinematicsError
from ..jit import njit, per_robot
from ..tolerances import TOL
from .label_geometry import _geometry
from .layout import Layout

if TYPE_CHECKING:
    from ..chain.model import Arm as Robot

__all__ = ["CHAIN", "LABELS", "chain_constants", "sincos", "atan2", "atan2_lanes", "wrap", "residual", "rotation_gap", "fk_rows",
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
    """``(sin x, cos x)``: Cody-Waite reduction by pi/2 and fdlibm's kernel polynomials."""
    k = math.floor(x * 0.63661977236758134308 + 0.5)
    r = (x - k * 1.57079632673412561417) - k * 6.07710050650619224932e-11
    z = r * r
    s = r + r * z * (-1.66666666666666324348e-01 + z * (8.33333333332248946124e-03 + z * (
        -1.98412698298579493134e-04 + z * (2.75573137070700676789e-06 + z * (
            -2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))))
    c = 1.0 - 0.5 * z + z * z * (4.16666666666666019037e-02 + z * (-1.38888888888741095749e-03 + z * (
        2.48015872894767294178e-05 + z * (-2.75573143513906633035e-07 + z * (
            2.08757232129817482790e-09 - z * 1.13596475577881948265e-11)))))
    q = int(k) & 3
    if q == 0:
        return s, c
    if q == 1:
        return c, -s
    if q == 2:
        return -s, -c
    return -c, s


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


@njit(cache=True, error_model="numpy")
def fk_rows(c, Q, n, out, w1):
    """TCP poses of ``Q[:n]`` by the robot's chain (:data:`CHAIN`'s ``W``, ``Tb``, ``F``, walked by
    :mod:`kr16kin.chain.kernel`) into ``out[:n]`` (4x4), and the wrist points (``wrist``: where axis 5
    passes nearest axis 4, fixed in link 4) in joint-1 coordinates into ``w1[:n]`` (3,). Consecutive
    rows sharing A1-A3 (the two wrist branches of one arm posture) share the chain up to joint 3,
    computed once."""
    W = c[_C.W].reshape(6, 3, 10)
    Tb = c[_C.Tb].reshape(4, 4)
    F = c[_C.F].reshape(4, 4)
    wr = c[_C.wrist]
    base = ck.frame(Tb)
    k3 = base  # frame after joint 3
    a1 = base  # frame of joint 1
    pq0 = pq1 = pq2 = math.nan
    for m in range(n):
        q = Q[m]
        if q[0] == pq0 and q[1] == pq1 and q[2] == pq2:
            i0 = 3
            f = k3
        else:
            i0 = 0
            f = base
            pq0, pq1, pq2 = q[0], q[1], q[2]
        for i in range(i0, 6):
            s, co = sincos(q[i])
            f = ck.joint(W, i, s, co, f)
            if i == 3:  # the wrist point (fixed in link 4), in joint-1 coordinates
                x, y, z = ck.direction(f, wr[0], wr[1], wr[2])
                dx, dy, dz = f[9] + x - a1[9], f[10] + y - a1[10], f[11] + z - a1[11]
                w1[m, 0] = a1[0] * dx + a1[3] * dy + a1[6] * dz
                w1[m, 1] = a1[1] * dx + a1[4] * dy + a1[7] * dz
                w1[m, 2] = a1[2] * dx + a1[5] * dy + a1[8] * dz
            elif i == 0:
                a1 = f
            elif i == 2:
                k3 = f
        ck.put_pose(f, F, out[m])


@njit(cache=True, error_model="numpy")
def labels(c, Q, codes):
    """``codes[k]`` := :func:`label_code` of ``Q[k]`` (``(K, 6)``), wrist points by :func:`fk_rows`."""
    n = Q.shape[0]
    out = np.empty((n, 4, 4))
    w1 = np.empty((n, 3))
    fk_rows(c, Q, n, out, w1)
    f = c[_C.forward]
    for k in range(n):
        codes[k] = label_code(Q[k], w1[k, 0], w1[k, 1], w1[k, 2], f[0], f[1], f[2], c[_C.phi], c[_C.tol_label_tie])
