"""Compiled (numba) batched forward kinematics of a serial revolute chain.

:meth:`kr16kin.robot.Robot.fk_batch` calls :func:`fk_batch` with the robot's per-joint table
``W`` of shape ``(dof, 3, 10)``: joint ``i`` has the rotation ``R_i(q) = A0 + sin q A1 + cos q A2``
(``A0 = W[i, :, 0:3]``, ``A1 = W[i, :, 3:6]``, ``A2 = W[i, :, 6:9]``: its placement times the
Rodrigues rotation about its axis) and the translation ``P_i = W[i, :, 9]``, so that

    T(q) = T_base_world @ prod_i [[R_i(q_i), P_i], [0, 1]] @ F,   F = T_last_tip @ tool.

Generic in the chain (any number of revolute joints, any axes); configurations are handled
one at a time in scalar code (no temporaries), which removes the fixed cost of the numpy
paths on small batches (the swarms of the Bees Algorithm) and is faster on large ones too.

Compiled on first use and cached on disk (``cache=True``, :mod:`kr16kin.jit`); imported lazily by the robot so
that ``import kr16kin`` does not load numba.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import njit

__all__ = ["fk_batch"]


@njit(cache=True, nogil=True, error_model="numpy")
def fk_batch(q, W, Tb, F, out):  # pragma: no cover - compiled
    """``out[k] = Tb @ prod_i [[R_i(q[k, i]), P_i], [0, 1]] @ F`` for each row of ``q`` ``(N, dof)``.

    ``W`` ``(dof, 3, 10)`` as in the module docstring, ``Tb`` and ``F`` ``(4, 4)`` rigid
    transforms, ``out`` ``(N, 4, 4)`` written in place (its last row set to 0 0 0 1).
    """
    n, dof = q.shape
    R = np.empty((3, 3))
    p = np.empty(3)
    Ri = np.empty((3, 3))
    for k in range(n):
        for r in range(3):
            for j in range(3):
                R[r, j] = Tb[r, j]
            p[r] = Tb[r, 3]
        for i in range(dof):
            s = math.sin(q[k, i])
            c = math.cos(q[k, i])
            for r in range(3):
                for j in range(3):
                    Ri[r, j] = W[i, r, j] + s * W[i, r, 3 + j] + c * W[i, r, 6 + j]
            for r in range(3):
                r0, r1, r2 = R[r, 0], R[r, 1], R[r, 2]
                p[r] += r0 * W[i, 0, 9] + r1 * W[i, 1, 9] + r2 * W[i, 2, 9]
                R[r, 0] = r0 * Ri[0, 0] + r1 * Ri[1, 0] + r2 * Ri[2, 0]
                R[r, 1] = r0 * Ri[0, 1] + r1 * Ri[1, 1] + r2 * Ri[2, 1]
                R[r, 2] = r0 * Ri[0, 2] + r1 * Ri[1, 2] + r2 * Ri[2, 2]
        for r in range(3):
            r0, r1, r2 = R[r, 0], R[r, 1], R[r, 2]
            for j in range(3):
                out[k, r, j] = r0 * F[0, j] + r1 * F[1, j] + r2 * F[2, j]
            out[k, r, 3] = p[r] + r0 * F[0, 3] + r1 * F[1, 3] + r2 * F[2, 3]
        out[k, 3, 0] = 0.0
        out[k, 3, 1] = 0.0
        out[k, 3, 2] = 0.0
        out[k, 3, 3] = 1.0
    return out
