"""The one compiled (numba) chain kernel: forward kinematics of a serial revolute chain and its Jacobian.

Every compiled caller walks the chain with the functions here: :meth:`kr16kin.Robot.fk_batch`
(:func:`fk_batch`), the IK kernels (:mod:`kr16kin.ik.chain_kernels`, the Newton refiner of
:mod:`kr16kin.ik.refine`, the general solver), the capability map's Jacobian determinant
(:mod:`kr16kin.reach.kernels`) and the broad phase (:mod:`kr16kin.cell.broadphase_kernel`).
The frame helpers (:func:`frame` to :func:`put_pose`, scalar code on 12-tuples) are in-line
functions (``inline="always"``): numba compiles each into its caller, so a caller pays no call
and keeps its own choice of trigonometry (``s, c`` are arguments); :func:`pose`, :func:`frames`
and :func:`jacobian` are compiled once each and called (LLVM inlines them where it pays: typed
into every call site instead, they made the Newton refiner's compile several times longer).

The chain: the robot's per-joint table ``W`` of shape ``(dof, 3, 10)``
(:attr:`kr16kin.chain.JointTable.rodrigues`): joint ``i`` first moves by its placement's
translation ``P_i = W[i, :, 9]``, then turns by ``R_i(q) = A0 + sin q A1 + cos q A2``
(``A0 = W[i, :, 0:3]``, ``A1 = W[i, :, 3:6]``, ``A2 = W[i, :, 6:9]``: its placement's
rotation times the Rodrigues rotation about its axis), so that

    T(q) = Tb @ prod_i [[R_i(q_i), P_i], [0, 1]] @ F,   Tb base <- world, F = T_last_tip @ tool.

A *frame* is a 12-tuple of floats ``(r00, r01, r02, r10, ..., r22, px, py, pz)`` (rotation
row by row, then the origin): scalars, which the compiler keeps in registers (no temporaries).

Signature convention: the chain's constants first (``W``, then ``axes`` ``(dof, 3)``, the
unit joint axes in the joints' own frames, where needed, then ``Tb``, ``F`` ``(4, 4)``), then
the configuration, then the outputs written in place. :func:`fk_batch` (rows first, for
:func:`kr16kin.parallel.run_rows`) is the batched entry point of :meth:`kr16kin.Robot.fk_batch`.

Compiled on first use and cached on disk (``cache=True``, :mod:`kr16kin.jit`); imported lazily by the robot so
that ``import kr16kin`` does not load numba.
"""

from __future__ import annotations

import math

from ..jit import njit

__all__ = ["frame", "translate", "rotate", "joint", "direction", "put_pose", "pose", "frames", "jacobian",
           "fk_batch"]


@njit(cache=True, inline="always", error_model="numpy")
def frame(T):  # pragma: no cover - compiled
    """The frame (12-tuple) of the 4x4 rigid transform ``T``."""
    return (T[0, 0], T[0, 1], T[0, 2], T[1, 0], T[1, 1], T[1, 2], T[2, 0], T[2, 1], T[2, 2],
            T[0, 3], T[1, 3], T[2, 3])


@njit(cache=True, inline="always", error_model="numpy")
def translate(W, i, f):  # pragma: no cover - compiled
    """Frame ``f`` moved by joint ``i``'s placement translation ``P_i`` (the joint's origin)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz = f
    tx, ty, tz = W[i, 0, 9], W[i, 1, 9], W[i, 2, 9]
    return (r00, r01, r02, r10, r11, r12, r20, r21, r22,
            px + r00 * tx + r01 * ty + r02 * tz, py + r10 * tx + r11 * ty + r12 * tz,
            pz + r20 * tx + r21 * ty + r22 * tz)


@njit(cache=True, inline="always", error_model="numpy")
def rotate(W, i, s, c, f):  # pragma: no cover - compiled
    """Frame ``f`` turned by joint ``i``'s ``R_i(q) = A0 + s A1 + c A2`` (``s, c = sin q, cos q``)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz = f
    m00 = W[i, 0, 0] + s * W[i, 0, 3] + c * W[i, 0, 6]
    m01 = W[i, 0, 1] + s * W[i, 0, 4] + c * W[i, 0, 7]
    m02 = W[i, 0, 2] + s * W[i, 0, 5] + c * W[i, 0, 8]
    m10 = W[i, 1, 0] + s * W[i, 1, 3] + c * W[i, 1, 6]
    m11 = W[i, 1, 1] + s * W[i, 1, 4] + c * W[i, 1, 7]
    m12 = W[i, 1, 2] + s * W[i, 1, 5] + c * W[i, 1, 8]
    m20 = W[i, 2, 0] + s * W[i, 2, 3] + c * W[i, 2, 6]
    m21 = W[i, 2, 1] + s * W[i, 2, 4] + c * W[i, 2, 7]
    m22 = W[i, 2, 2] + s * W[i, 2, 5] + c * W[i, 2, 8]
    return (r00 * m00 + r01 * m10 + r02 * m20, r00 * m01 + r01 * m11 + r02 * m21, r00 * m02 + r01 * m12 + r02 * m22,
            r10 * m00 + r11 * m10 + r12 * m20, r10 * m01 + r11 * m11 + r12 * m21, r10 * m02 + r11 * m12 + r12 * m22,
            r20 * m00 + r21 * m10 + r22 * m20, r20 * m01 + r21 * m11 + r22 * m21, r20 * m02 + r21 * m12 + r22 * m22,
            px, py, pz)


@njit(cache=True, inline="always", error_model="numpy")
def joint(W, i, s, c, f):  # pragma: no cover - compiled
    """Frame ``f`` carried through joint ``i`` at ``s, c = sin q_i, cos q_i`` (:func:`translate`, then
    :func:`rotate`): its origin is joint ``i``'s origin, its rotation the frame after the joint."""
    return rotate(W, i, s, c, translate(W, i, f))


@njit(cache=True, inline="always", error_model="numpy")
def direction(f, x, y, z):  # pragma: no cover - compiled
    """The vector ``(x, y, z)`` of frame ``f``'s axes in its parent's axes (the rotation applied)."""
    return (f[0] * x + f[1] * y + f[2] * z, f[3] * x + f[4] * y + f[5] * z, f[6] * x + f[7] * y + f[8] * z)


@njit(cache=True, inline="always", error_model="numpy")
def put_pose(f, F, T):  # pragma: no cover - compiled
    """``T`` (4x4) := frame ``f`` times the rigid transform ``F`` (last row 0 0 0 1)."""
    for k in range(4):
        T[0, k] = f[0] * F[0, k] + f[1] * F[1, k] + f[2] * F[2, k]
        T[1, k] = f[3] * F[0, k] + f[4] * F[1, k] + f[5] * F[2, k]
        T[2, k] = f[6] * F[0, k] + f[7] * F[1, k] + f[8] * F[2, k]
    T[0, 3] += f[9]
    T[1, 3] += f[10]
    T[2, 3] += f[11]
    T[3, 0] = T[3, 1] = T[3, 2] = 0.0
    T[3, 3] = 1.0


@njit(cache=True, error_model="numpy")
def pose(W, Tb, F, q, T):  # pragma: no cover - compiled
    """``T`` (4x4) := the TCP pose at ``q`` (``(dof,)``, any number of joints)."""
    f = frame(Tb)
    for i in range(q.shape[0]):
        f = joint(W, i, math.sin(q[i]), math.cos(q[i]), f)
    put_pose(f, F, T)


@njit(cache=True, error_model="numpy")
def frames(W, axes, Tb, F, q, z, o, T):  # pragma: no cover - compiled
    """TCP pose ``T`` (4x4), joint axes ``z`` ``(dof, 3)`` and joint origins ``o`` ``(dof, 3)`` at ``q``
    (base frame)."""
    f = frame(Tb)
    for i in range(q.shape[0]):
        f = joint(W, i, math.sin(q[i]), math.cos(q[i]), f)
        o[i, 0], o[i, 1], o[i, 2] = f[9], f[10], f[11]
        z[i, 0], z[i, 1], z[i, 2] = direction(f, axes[i, 0], axes[i, 1], axes[i, 2])
    put_pose(f, F, T)


@njit(cache=True, error_model="numpy")
def jacobian(W, axes, Tb, F, q, T, J):  # pragma: no cover - compiled
    """TCP pose ``T`` (4x4) and the geometric Jacobian ``J`` (6 x dof, rows ``[v; w]``: columns
    ``[z_i x (p - o_i); z_i]``, base frame) at ``q``."""
    f = frame(Tb)
    n = q.shape[0]
    for i in range(n):
        f = joint(W, i, math.sin(q[i]), math.cos(q[i]), f)
        J[0, i], J[1, i], J[2, i] = f[9], f[10], f[11]  # the origin, for now
        J[3, i], J[4, i], J[5, i] = direction(f, axes[i, 0], axes[i, 1], axes[i, 2])
    put_pose(f, F, T)
    for i in range(n):
        dx, dy, dz = T[0, 3] - J[0, i], T[1, 3] - J[1, i], T[2, 3] - J[2, i]
        J[0, i] = J[4, i] * dz - J[5, i] * dy
        J[1, i] = J[5, i] * dx - J[3, i] * dz
        J[2, i] = J[3, i] * dy - J[4, i] * dx


@njit(cache=True, nogil=True, error_model="numpy")
def fk_batch(q, W, Tb, F, out):  # pragma: no cover - compiled
    """``out[k]`` := :func:`pose` at each row of ``q`` ``(N, dof)``; ``out`` ``(N, 4, 4)``."""
    for k in range(q.shape[0]):
        pose(W, Tb, F, q[k], out[k])
    return out
