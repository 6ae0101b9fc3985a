"""Small dense linear algebra of the general 6R solver, compiled (numba): what its kernels call in-line.

Greedy de-duplication of solutions (mod 2 pi); rigid motions (inverse, rotation about an axis,
the loop's links, the action on line vectors) and the matrix-vector product; LU with partial pivoting and its solve; the
eigenvalues of a real Hessenberg matrix (Numerical Recipes' ``balanc``/``hqr``: balancing, then
Francis double-shift QR) for the companion matrix of the elimination's polynomial; near-null
vectors by inverse iteration and their separation by the monomials' shift structure; the
smallest singular value of a 6x6 Jacobian (power iteration on ``(J^T J)^-1``, with
:func:`kr16kin.ik.refine.solve6`'s pivot test, one LU). Compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from ..refine import lu6, lu6_solve

__all__ = ["distinct", "line_rep", "loop_links", "rot3", "inv_rigid", "mv", "lu", "det", "lu_solve", "balance", "hqr", "null_vectors", "split2", "smallest_singular_value", "mv_rot", "line_apply"]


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
def balance(a, n):
    """Numerical Recipes ``balanc`` on ``a[1:n+1, 1:n+1]`` (radix 2)."""
    done = False
    while not done:
        done = True
        for i in range(1, n + 1):
            r = c = 0.0
            for j in range(1, n + 1):
                if j != i:
                    c += abs(a[j, i])
                    r += abs(a[i, j])
            if c != 0.0 and r != 0.0:
                g = r / 2.0
                f = 1.0
                s = c + r
                while c < g:
                    f *= 2.0
                    c *= 4.0
                g = r * 2.0
                while c > g:
                    f /= 2.0
                    c /= 4.0
                if (c + r) / f < 0.95 * s:
                    done = False
                    g = 1.0 / f
                    for j in range(1, n + 1):
                        a[i, j] *= g
                    for j in range(1, n + 1):
                        a[j, i] *= f


@njit(cache=True, error_model="numpy")
def hqr(a, n, wr, wi):  # noqa: C901 - the classic routine, kept in its published shape
    """Eigenvalues of the upper Hessenberg ``a[1:n+1, 1:n+1]`` (destroyed) into ``wr, wi`` (1-based),
    Numerical Recipes ``hqr`` (Francis double shift, exceptional shifts at 10 and 20); False when
    an eigenvalue takes more than 60 iterations."""
    anorm = 0.0
    for i in range(1, n + 1):
        for j in range(max(i - 1, 1), n + 1):
            anorm += abs(a[i, j])
    nn = n
    t = 0.0
    p = q = r = x = y = z = w = 0.0
    while nn >= 1:
        its = 0
        while True:
            l = 1
            for ll in range(nn, 1, -1):
                s = abs(a[ll - 1, ll - 1]) + abs(a[ll, ll])
                if s == 0.0:
                    s = anorm
                if abs(a[ll, ll - 1]) + s == s:
                    a[ll, ll - 1] = 0.0
                    l = ll
                    break
            x = a[nn, nn]
            if l == nn:
                wr[nn] = x + t
                wi[nn] = 0.0
                nn -= 1
            else:
                y = a[nn - 1, nn - 1]
                w = a[nn, nn - 1] * a[nn - 1, nn]
                if l == nn - 1:
                    p = 0.5 * (y - x)
                    q = p * p + w
                    z = math.sqrt(abs(q))
                    x += t
                    if q >= 0.0:
                        z = p + (z if p >= 0 else -z)
                        wr[nn - 1] = wr[nn] = x + z
                        if z != 0.0:
                            wr[nn] = x - w / z
                        wi[nn - 1] = wi[nn] = 0.0
                    else:
                        wr[nn - 1] = wr[nn] = x + p
                        wi[nn - 1] = -z
                        wi[nn] = z
                    nn -= 2
                else:
                    if its == 60:
                        return False
                    if its == 10 or its == 20 or its == 40:
                        t += x
                        for i in range(1, nn + 1):
                            a[i, i] -= x
                        s = abs(a[nn, nn - 1]) + abs(a[nn - 1, nn - 2])
                        y = x = 0.75 * s
                        w = -0.4375 * s * s
                    its += 1
                    m = nn - 2
                    while m >= l:
                        z = a[m, m]
                        r = x - z
                        s = y - z
                        p = (r * s - w) / a[m + 1, m] + a[m, m + 1]
                        q = a[m + 1, m + 1] - z - r - s
                        r = a[m + 2, m + 1]
                        s = abs(p) + abs(q) + abs(r)
                        p /= s
                        q /= s
                        r /= s
                        if m == l:
                            break
                        u = abs(a[m, m - 1]) * (abs(q) + abs(r))
                        v = abs(p) * (abs(a[m - 1, m - 1]) + abs(z) + abs(a[m + 1, m + 1]))
                        if u + v == v:
                            break
                        m -= 1
                    for i in range(m + 2, nn + 1):
                        a[i, i - 2] = 0.0
                        if i != m + 2:
                            a[i, i - 3] = 0.0
                    for k in range(m, nn):
                        if k != m:
                            p = a[k, k - 1]
                            q = a[k + 1, k - 1]
                            r = 0.0
                            if k != nn - 1:
                                r = a[k + 2, k - 1]
                            x = abs(p) + abs(q) + abs(r)
                            if x != 0.0:
                                p /= x
                                q /= x
                                r /= x
                        s = math.sqrt(p * p + q * q + r * r)
                        if p < 0:
                            s = -s
                        if s != 0.0:
                            if k == m:
                                if l != m:
                                    a[k, k - 1] = -a[k, k - 1]
                            else:
                                a[k, k - 1] = -s * x
                            p += s
                            x = p / s
                            y = q / s
                            z = r / s
                            q /= p
                            r /= p
                            for j in range(k, nn + 1):
                                p = a[k, j] + q * a[k + 1, j]
                                if k != nn - 1:
                                    p += r * a[k + 2, j]
                                    a[k + 2, j] -= p * z
                                a[k + 1, j] -= p * y
                                a[k, j] -= p * x
                            mmin = nn if nn < k + 3 else k + 3
                            for i in range(l, mmin + 1):
                                p = x * a[i, k] + y * a[i, k + 1]
                                if k != nn - 1:
                                    p += z * a[i, k + 2]
                                    a[i, k + 2] -= p * r
                                a[i, k + 1] -= p * q
                                a[i, k] -= p
            if not (l < nn - 1):
                break
    return True


@njit(cache=True, error_model="numpy")
def null_vectors(S, k, Vout):
    """``k`` (<= 2) orthonormal vectors spanning the near-null space of ``S`` (12 x 12), by inverse
    iteration (2 sweeps) into ``Vout[:, :k]``."""
    A = S.copy()
    piv = np.empty(12, np.int64)
    lu(A, piv)
    for i in range(k):
        for r in range(12):
            Vout[r, i] = math.sin(1.7 * r + 2.3 * i + 0.5)  # fixed start vectors
    b = np.empty(12)
    for _ in range(2):
        for i in range(k):
            for r in range(12):
                b[r] = Vout[r, i]
            lu_solve(A, piv, b)
            for j in range(i):  # Gram-Schmidt against the earlier ones
                d = 0.0
                for r in range(12):
                    d += b[r] * Vout[r, j]
                for r in range(12):
                    b[r] -= d * Vout[r, j]
            nrm = 0.0
            for r in range(12):
                nrm += b[r] * b[r]
            nrm = math.sqrt(nrm)
            if not (nrm > 0.0) or not (nrm < 1e300):
                nrm = 1.0
            for r in range(12):
                Vout[r, i] = b[r] / nrm


@njit(cache=True, error_model="numpy")
def split2(V, out):
    """Two monomial vectors in the span of ``V[:, :2]`` (shift structure, 2 x 2 eigenproblem of
    ``M_b + 0.618 M_c``); False when its eigenvalues are complex (leave ``V``'s own columns)."""
    # least squares M = (lo^T lo)^-1 lo^T hi for the x_b shift (rows i <= 2 -> i + 1) and x_c (j <= 1 -> j + 1)
    G = np.zeros((2, 2))
    H = np.zeros((2, 2))
    for i in range(3):
        for j in range(3):
            lo, hi = 3 * i + j, 3 * i + 3 + j
            for a in range(2):
                for b in range(2):
                    G[a, b] += V[lo, a] * V[lo, b]
                    H[a, b] += V[lo, a] * V[hi, b]
    Gc = np.zeros((2, 2))
    Hc = np.zeros((2, 2))
    for i in range(4):
        for j in range(2):
            lo, hi = 3 * i + j, 3 * i + j + 1
            for a in range(2):
                for b in range(2):
                    Gc[a, b] += V[lo, a] * V[lo, b]
                    Hc[a, b] += V[lo, a] * V[hi, b]
    M = np.empty((2, 2))
    for (GG, HH, f) in ((G, H, 1.0), (Gc, Hc, 0.6180339887)):
        det = GG[0, 0] * GG[1, 1] - GG[0, 1] * GG[1, 0]
        if det == 0.0:
            return False
        i00, i01, i10, i11 = GG[1, 1] / det, -GG[0, 1] / det, -GG[1, 0] / det, GG[0, 0] / det
        for b in range(2):
            m0 = i00 * HH[0, b] + i01 * HH[1, b]
            m1 = i10 * HH[0, b] + i11 * HH[1, b]
            if f == 1.0:
                M[0, b], M[1, b] = m0, m1
            else:
                M[0, b] += f * m0
                M[1, b] += f * m1
    tr = M[0, 0] + M[1, 1]
    dt = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
    disc = 0.25 * tr * tr - dt
    if disc < 0.0:
        return False
    sq = math.sqrt(disc)
    for n in range(2):
        lam = 0.5 * tr + (sq if n == 0 else -sq)
        # (M - lam I) c = 0
        a, b = M[0, 0] - lam, M[0, 1]
        c, d = M[1, 0], M[1, 1] - lam
        if abs(a) + abs(b) >= abs(c) + abs(d):
            c0, c1 = -b, a
        else:
            c0, c1 = -d, c
        for r in range(12):
            out[r, n] = V[r, 0] * c0 + V[r, 1] * c1
    return True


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
