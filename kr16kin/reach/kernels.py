"""Compiled (numba, ``nogil``) reduction of one capability-map chunk: counts and manipulability.

Input: the closed-form IK of ``V * M`` targets, voxel-major (target ``v * M + m`` is voxel
``v`` with orientation ``m``): all 8 branches ``Q`` ``(V M, 8, 6)`` [rad] and a mask ``ok``
``(V M, 8)`` of the solutions that count (in limits, and collision-free when a scene is
given). Output per voxel:

* ``counts[v, i]``: orientations whose branch ``i`` counts;
* ``reach[v]``: orientations with at least one counting branch;
* ``manip[v]``: the largest Yoshikawa manipulability ``|det J|`` [m^3] over the counting
  solutions (NaN when there is none).

``J`` is the 6x6 geometric Jacobian. Its determinant does not depend on the point it is
taken at nor on the frame it is expressed in (both change ``J`` by a block-triangular
factor of determinant +-1), nor on ``q1`` (it turns every joint axis rigidly) or ``q6``
(it moves no joint axis). So the columns are taken as the Plücker lines ``(p_i x z_i,
z_i)`` of the joint axes (``z_i`` the direction, ``p_i`` the origin) in the chain's first
frame at ``q1 = 0``, where the lines of joints 1 and 2 are constant: with the complete QR
factorisation ``[c1 c2] = U [S; 0]`` of those two columns (computed once,
:func:`kr16kin.reach.chunk.jacobian_tables`), ``|det J| = |det S| |det(G [c3 .. c6])|``
with ``G`` the last four rows of ``U^T``: one 4x4 determinant per solution. The lines of
joints 3-6 are walked from the chain's Rodrigues table ``W`` ``(6, 3, 10)`` (``R_i(q) = A0 +
sin q A1 + cos q A2``, translation ``P_i``; walked by the chain kernel :mod:`kr16kin.chain.kernel`)
and each joint's axis in its parent's frame ``b`` ``(6, 3)``, from ``R1`` (the frame after
joint 1 at ``q1 = 0``) and ``p2`` (joint 2's origin). tests/test_reach.py checks the value
against ``numpy.linalg.det`` of Pinocchio's Jacobian.

Compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np

from ..chain import kernel as ck
from ..jit import njit

__all__ = ["reduce_chunk", "det_jacobian"]


#: The column pairs ``(i, j)``, ``i < j``, of a 4x4 matrix; pair ``5 - k`` is the complement of pair ``k``.
_PAIRS = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _det4(A):  # pragma: no cover - compiled
    """Determinant of the 4x4 ``A`` by 2x2 minors (Laplace along the first two rows): the sum over
    the column pairs of the sign times the minor of rows 0-1 times the complementary minor of rows 2-3."""
    d = 0.0
    for k in range(6):
        i, j = _PAIRS[k]
        m, n = _PAIRS[5 - k]
        top = A[0, i] * A[1, j] - A[1, i] * A[0, j]
        d += (-1.0 if k == 1 or k == 4 else 1.0) * top * (A[2, m] * A[3, n] - A[3, m] * A[2, n])
    return d


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _abs_det_jacobian(q, W, b, R1, p2, G, det_s, Y):  # pragma: no cover - compiled
    """``|det J(q)|`` (module doc); ``Y`` (4, 4) is scratch. The chain walked by :mod:`kr16kin.chain.kernel`."""
    f = (R1[0, 0], R1[0, 1], R1[0, 2], R1[1, 0], R1[1, 1], R1[1, 2], R1[2, 0], R1[2, 1], R1[2, 2], p2[0], p2[1], p2[2])
    f = ck.rotate(W, 1, math.sin(q[1]), math.cos(q[1]), f)
    for i in range(2, 6):
        f = ck.translate(W, i, f)  # at joint i's origin
        p0, p1, p2_ = f[9], f[10], f[11]
        z0, z1, z2 = ck.direction(f, b[i, 0], b[i, 1], b[i, 2])
        m0 = p1 * z2 - p2_ * z1
        m1 = p2_ * z0 - p0 * z2
        m2 = p0 * z1 - p1 * z0
        for r in range(4):
            Y[r, i - 2] = G[r, 0] * m0 + G[r, 1] * m1 + G[r, 2] * m2 + G[r, 3] * z0 + G[r, 4] * z1 + G[r, 5] * z2
        if i == 5:
            break
        f = ck.rotate(W, i, math.sin(q[i]), math.cos(q[i]), f)
    return abs(det_s * _det4(Y))


@njit(cache=True, nogil=True, error_model="numpy")
def det_jacobian(Q, W, b, R1, p2, G, det_s, out):  # pragma: no cover - compiled
    """``out[k] = |det J(Q[k])|`` [m^3] for configurations ``Q`` ``(K, 6)``."""
    Y = np.empty((4, 4))
    for k in range(Q.shape[0]):
        out[k] = _abs_det_jacobian(Q[k], W, b, R1, p2, G, det_s, Y)


@njit(cache=True, nogil=True, error_model="numpy")
def reduce_chunk(Q, ok, M, W, b, R1, p2, G, det_s, with_manip, counts, reach, manip):  # pragma: no cover - compiled
    """Per voxel (``V = len(reach)``) the counts over its ``M`` orientations (see the module doc)."""
    Y = np.empty((4, 4))
    V = reach.shape[0]
    for v in range(V):
        n_any = 0
        best = -1.0
        for i in range(8):
            counts[v, i] = 0
        for m in range(M):
            k = v * M + m
            hit = False
            for i in range(8):
                if ok[k, i]:
                    counts[v, i] += 1
                    hit = True
                    if with_manip:
                        best = max(best, _abs_det_jacobian(Q[k, i], W, b, R1, p2, G, det_s, Y))
            if hit:
                n_any += 1
        reach[v] = n_any
        manip[v] = best if best >= 0.0 else np.nan
