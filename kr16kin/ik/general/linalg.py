"""Small dense linear algebra of the general 6R solver, compiled (numba): what its kernels call in-line.

Greedy de-duplication of solutions (mod 2 pi); rigid motions (inverse, rotation about an axis,
the loop's links, the action on line vectors) and the matrix-vector product; LU with partial pivoting and its solve (the
eigenvalues and near-null vectors are in :mod:`.eigen`); the smallest singular value of a 6x6 Jacobian (power iteration on ``(J^T J)^-1``, with
:func:`kr16kin.ik.refine.solve6`'s pivot test, one LU). Compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from ..refine import lu6, lu6_solve

__all__ = ["distinct", "line_rep", "loop_links", "rot3", "inv_rigid", "mv", "lu", "det", "lu_solve", "smallest_singular_value", "mv_rot", "line_apply"]


@njit(cache=True, error_model="numpy")
def inv_rigid(T, out):
    for r in range(3):
        for c in range(3):
            out[r, c] = T[c, r]
        out[r, 3] = -(T[0, r] * T[0, 3] + T[1, r] * T[1, 3] + T[2, r] * T[2, 3])
        out[3, r] = 0.0
    out[3, 3] = 1.0


@njit(cache=True, inline="always", error_model="numpy")
def _matmul(A, B, out):
    """``out`` := ``A @ B`` (square matrices of ``out``'s size, summed in index order)."""
    n = out.shape[0]
    for r in range(n):
        for c in range(n):
            acc = 0.0
            for m in range(n):
                acc += A[r, m] * B[m, c]
            out[r, c] = acc


@njit(cache=True, error_model="numpy")
def mv(M, v, out):
    n, m = M.shape
    for r in range(n):
        acc = 0.0
        for c in range(m):
            acc += M[r, c] * v[c]
        out[r] = acc


@njit(cache=True, error_model="numpy")
def lu(A, piv):
    """In-place LU with partial pivoting of ``A`` (n x n); returns the determinant."""
    n = A.shape[0]
    det = 1.0
    scale = 0.0
    for r in range(n):
        for c in range(n):
            if abs(A[r, c]) > scale:
                scale = abs(A[r, c])
    tiny = 1e-300 + 1e-18 * scale
    for k in range(n):
        p = k
        for r in range(k + 1, n):
            if abs(A[r, k]) > abs(A[p, k]):
                p = r
        piv[k] = p
        if p != k:
            det = -det
            for c in range(n):
                A[k, c], A[p, c] = A[p, c], A[k, c]
        d = A[k, k]
        det *= d
        if abs(d) < tiny:
            d = tiny if d >= 0 else -tiny
            A[k, k] = d
        for r in range(k + 1, n):
            f = A[r, k] / d
            A[r, k] = f
            for c in range(k + 1, n):
                A[r, c] -= f * A[k, c]
    return det


@njit(cache=True, error_model="numpy")
def det(A):
    """The determinant of ``A`` (n x n, destroyed) by Gaussian elimination with partial pivoting; 0 at an
    exactly zero pivot."""
    n = A.shape[0]
    d = 1.0
    for k in range(n):
        p = k
        for r in range(k + 1, n):
            if abs(A[r, k]) > abs(A[p, k]):
                p = r
        if p != k:
            d = -d
            for c in range(k, n):
                A[k, c], A[p, c] = A[p, c], A[k, c]
        a = A[k, k]
        if a == 0.0:
            return 0.0
        d *= a
        for r in range(k + 1, n):
            f = A[r, k] / a
            for c in range(k + 1, n):
                A[r, c] -= f * A[k, c]
    return d


@njit(cache=True, error_model="numpy")
def lu_solve(A, piv, b):
    """Solve in place with the factors of :func:`_lu`."""
    n = A.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            b[k], b[p] = b[p], b[k]
    for r in range(n):
        for c in range(r):
            b[r] -= A[r, c] * b[c]
    for r in range(n - 1, -1, -1):
        for c in range(r + 1, n):
            b[r] -= A[r, c] * b[c]
        b[r] /= A[r, r]


@njit(cache=True, error_model="numpy")
def smallest_singular_value(J, A, G, x, y):
    """Smallest singular value of ``J`` (6x6): ``1 / sqrt(largest eigenvalue of (J^T J)^-1)`` by 12
    steps of power iteration on one LU factorisation of ``J^T J`` (:func:`kr16kin.ik.refine.lu6`, in the scratch
    ``A`` (6, 7)); 0 when ``J^T J`` is numerically singular (a pivot under 1e-13 of its largest entry)."""
    _matmul(J.T, J, G)
    if not lu6(G, A):
        return 0.0
    for r in range(6):
        x[r] = 1.0 + 0.1 * r
    lam = 0.0
    for _ in range(12):
        lu6_solve(A, x, y)
        nrm = 0.0
        for r in range(6):
            nrm += y[r] * y[r]
        nrm = math.sqrt(nrm)
        xn = 0.0
        for r in range(6):
            xn += x[r] * x[r]
        lam = nrm / math.sqrt(xn)
        for r in range(6):
            x[r] = y[r] / nrm
    return 1.0 / math.sqrt(lam) if lam > 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def distinct(Q, order, tol, keep):
    """Greedy de-duplication of the rows of ``Q`` (K, 6) visited in ``order``: a row is kept unless
    one already kept is within ``tol`` of it in every joint (angles mod 2 pi). The kept row
    indices go to ``keep[:m]`` in visiting order; returns ``m``."""
    two_pi = 2.0 * math.pi
    m = 0
    for a in range(len(order)):
        i = order[a]
        dup = False
        for b in range(m):
            j = keep[b]
            near = True
            for k in range(Q.shape[1]):
                d = abs(Q[i, k] - Q[j, k]) % two_pi
                if min(d, two_pi - d) >= tol:
                    near = False
                    break
            if near:
                dup = True
                break
        if not dup:
            keep[m] = i
            m += 1
    return m


@njit(cache=True, error_model="numpy")
def line_rep(T, M):
    """15 x 15 action of the rigid motion ``T`` on line vectors (as :func:`kr16kin.ik.general.elimination.line_rep`)."""
    for r in range(15):
        for c in range(15):
            M[r, c] = 0.0
    t0, t1, t2 = T[0, 3], T[1, 3], T[2, 3]
    tt = t0 * t0 + t1 * t1 + t2 * t2
    t = (t0, t1, t2)
    S = ((0.0, -t2, t1), (t2, 0.0, -t0), (-t1, t0, 0.0))
    for r in range(3):
        for c in range(3):
            R = T[r, c]
            M[r, c] = R
            M[3 + r, 3 + c] = R
            M[8 + r, 8 + c] = R
            M[11 + r, 11 + c] = R
        M[r, 14] = t[r]
        M[11 + r, 7] = -2.0 * t[r]
    for c in range(3):
        tr = t0 * T[0, c] + t1 * T[1, c] + t2 * T[2, c]
        M[6, c] = 2.0 * tr
        M[7, 3 + c] = tr
        for r in range(3):
            sr = S[r][0] * T[0, c] + S[r][1] * T[1, c] + S[r][2] * T[2, c]
            M[8 + r, 3 + c] = sr
            M[11 + r, 8 + c] = -2.0 * sr
            M[11 + r, 3 + c] = tt * T[r, c] - 2.0 * t[r] * tr
    M[6, 6] = M[7, 7] = M[14, 14] = 1.0
    M[6, 14] = tt


@njit(cache=True, error_model="numpy")
def mv_rot(K, v, out):
    """``out`` := ``K @ v`` for one part of a rotation's line representation (15 x 15,
    :func:`kr16kin.ik.general.elimination._rot_basis`): four equal 3 x 3 diagonal blocks at rows
    0, 3, 8, 11 and the scalars at 6, 7, 14; every other entry is 0 (39 products instead of 225)."""
    for s in (0, 3, 8, 11):
        v0, v1, v2 = v[s], v[s + 1], v[s + 2]
        for r in range(3):
            out[s + r] = K[s + r, s] * v0 + K[s + r, s + 1] * v1 + K[s + r, s + 2] * v2
    out[6] = K[6, 6] * v[6]
    out[7] = K[7, 7] * v[7]
    out[14] = K[14, 14] * v[14]


@njit(cache=True, error_model="numpy")
def line_apply(T, v, out):
    """``out`` := ``line_rep(T) @ v`` without forming the 15 x 15 matrix (``v``, ``out``: (15,), distinct)."""
    t0, t1, t2 = T[0, 3], T[1, 3], T[2, 3]
    tt = t0 * t0 + t1 * t1 + t2 * t2
    for s in (0, 3, 8, 11):
        v0, v1, v2 = v[s], v[s + 1], v[s + 2]
        for r in range(3):
            out[s + r] = T[r, 0] * v0 + T[r, 1] * v1 + T[r, 2] * v2  # R applied to each block
    p0, p1, p2 = out[0], out[1], out[2]
    l0, l1, l2 = out[3], out[4], out[5]
    m0, m1, m2 = out[8], out[9], out[10]
    tp = t0 * p0 + t1 * p1 + t2 * p2
    tl = t0 * l0 + t1 * l1 + t2 * l2
    v7, v14 = v[7], v[14]
    out[0], out[1], out[2] = p0 + t0 * v14, p1 + t1 * v14, p2 + t2 * v14
    out[6] = 2.0 * tp + v[6] + tt * v14
    out[7] = tl + v7
    out[8], out[9], out[10] = m0 + (t1 * l2 - t2 * l1), m1 + (t2 * l0 - t0 * l2), m2 + (t0 * l1 - t1 * l0)
    w0, w1, w2 = t1 * m2 - t2 * m1, t2 * m0 - t0 * m2, t0 * m1 - t1 * m0
    out[11] += tt * l0 - 2.0 * t0 * (tl + v7) - 2.0 * w0
    out[12] += tt * l1 - 2.0 * t1 * (tl + v7) - 2.0 * w1
    out[13] += tt * l2 - 2.0 * t2 * (tl + v7) - 2.0 * w2
    out[14] = v14


@njit(cache=True, error_model="numpy")
def loop_links(P, F, Twb, T, direction, X):
    """Loop links ``X`` (6, 4, 4) in loop order (see :class:`kr16kin.ik.general.elimination.Loop`)."""
    Tw = np.empty((4, 4))
    Ti = np.empty((4, 4))
    tmp = np.empty((4, 4))
    Xf = np.empty((6, 4, 4))
    _matmul(Twb, T, Tw)
    inv_rigid(Tw, Ti)
    for k in range(5):
        Xf[k] = P[k + 1]
    _matmul(F, Ti, tmp)
    _matmul(tmp, P[0], Xf[5])
    if direction == 1:
        for k in range(6):
            X[k] = Xf[k]
    else:
        for k in range(6):
            inv_rigid(Xf[(4 - k) % 6], X[k])


@njit(cache=True, error_model="numpy")
def rot3(a, q, R):
    s, c = math.sin(q), math.cos(q)
    v = 1.0 - c
    R[0, 0] = c + a[0] * a[0] * v
    R[0, 1] = a[0] * a[1] * v - a[2] * s
    R[0, 2] = a[0] * a[2] * v + a[1] * s
    R[1, 0] = a[1] * a[0] * v + a[2] * s
    R[1, 1] = c + a[1] * a[1] * v
    R[1, 2] = a[1] * a[2] * v - a[0] * s
    R[2, 0] = a[2] * a[0] * v - a[1] * s
    R[2, 1] = a[2] * a[1] * v + a[0] * s
    R[2, 2] = c + a[2] * a[2] * v
