"""Compiled (numba) Newton refinement of IK candidates on the exact model, for the general 6R solver.

:func:`refine` takes candidate joint vectors (from the Raghavan-Roth elimination,
:mod:`kr16kin.ik.elimination`) and runs Newton steps on the robot's own forward kinematics:
the chain of Pinocchio joint placements and axes in the per-joint tables ``W`` that
:meth:`kr16kin.Robot.fk_batch` uses (``M_i(q) = A0 + sin q A1 + cos q A2`` after the placement's
translation), with ``Tb`` (base <- world) before and ``F`` (last joint -> TCP) after.

One step: the error ``e = [p_d - p, log(R_d R^T)]`` (base frame; metres, radians), the
geometric Jacobian ``J`` (columns ``[z_i x (p - o_i); z_i]``), ``dq = J^-1 e`` (least squares when
``J`` is singular), halved up to 8 times until ``|e|`` decreases. It stops when both residuals are
at or under ``tol``, when a step no longer decreases the error, or after 6 steps still 1e-2 off
(a spurious root of the elimination). It also returns the smallest
singular value of ``J`` at the result (the singularity flag of the results).

Every compiled function that calls another lives in this file (numba's disk cache does not
follow calls into other files). Compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from ..jit import njit

__all__ = ["distinct", "fk_jac", "refine", "solutions"]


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
def fk_jac(W, axes, Tb, F, q, T, J):
    """TCP pose ``T`` (4x4) and base-frame Jacobian ``J`` (6x6, rows ``[v; w]``) at ``q``."""
    R = np.empty((3, 3))
    Rn = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            R[r, c] = Tb[r, c]
    p = np.array([Tb[0, 3], Tb[1, 3], Tb[2, 3]])
    org = np.empty((6, 3))
    z = np.empty((6, 3))
    for i in range(6):
        for r in range(3):
            p[r] += R[r, 0] * W[i, 0, 9] + R[r, 1] * W[i, 1, 9] + R[r, 2] * W[i, 2, 9]
        s, c = math.sin(q[i]), math.cos(q[i])
        for r in range(3):
            for k in range(3):
                acc = 0.0
                for m in range(3):
                    acc += R[r, m] * (W[i, m, k] + s * W[i, m, 3 + k] + c * W[i, m, 6 + k])
                Rn[r, k] = acc
        for r in range(3):
            for k in range(3):
                R[r, k] = Rn[r, k]
            org[i, r] = p[r]
            z[i, r] = R[r, 0] * axes[i, 0] + R[r, 1] * axes[i, 1] + R[r, 2] * axes[i, 2]
    for r in range(3):
        for k in range(4):
            T[r, k] = R[r, 0] * F[0, k] + R[r, 1] * F[1, k] + R[r, 2] * F[2, k]
        T[r, 3] += p[r]
    T[3, 0] = T[3, 1] = T[3, 2] = 0.0
    T[3, 3] = 1.0
    for i in range(6):
        dx, dy, dz = T[0, 3] - org[i, 0], T[1, 3] - org[i, 1], T[2, 3] - org[i, 2]
        J[0, i] = z[i, 1] * dz - z[i, 2] * dy
        J[1, i] = z[i, 2] * dx - z[i, 0] * dz
        J[2, i] = z[i, 0] * dy - z[i, 1] * dx
        J[3, i] = z[i, 0]
        J[4, i] = z[i, 1]
        J[5, i] = z[i, 2]


@njit(cache=True, error_model="numpy")
def _error(T, target, e):
    """``e = [p_d - p, log(R_d R^T)]`` (6,); returns (|position error|, rotation angle)."""
    for r in range(3):
        e[r] = target[r, 3] - T[r, 3]
    M = np.empty((3, 3))  # R_d R^T
    for r in range(3):
        for c in range(3):
            M[r, c] = target[r, 0] * T[c, 0] + target[r, 1] * T[c, 1] + target[r, 2] * T[c, 2]
    vx, vy, vz = M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]
    s2 = math.sqrt(vx * vx + vy * vy + vz * vz)  # 2 sin(angle)
    tr = M[0, 0] + M[1, 1] + M[2, 2]
    ang = math.atan2(0.5 * s2, 0.5 * (tr - 1.0))
    if ang < 1e-8:
        f = 0.5
    elif ang < math.pi - 1e-6:
        f = ang / s2
    else:  # near pi: axis from the symmetric part
        ax = np.array([math.sqrt(max(0.0, (M[0, 0] + 1.0) / 2.0)), math.sqrt(max(0.0, (M[1, 1] + 1.0) / 2.0)),
                       math.sqrt(max(0.0, (M[2, 2] + 1.0) / 2.0))])
        k = np.argmax(ax)
        if k == 0:
            ax[1] = math.copysign(ax[1], M[0, 1] + M[1, 0])
            ax[2] = math.copysign(ax[2], M[0, 2] + M[2, 0])
        elif k == 1:
            ax[0] = math.copysign(ax[0], M[0, 1] + M[1, 0])
            ax[2] = math.copysign(ax[2], M[1, 2] + M[2, 1])
        else:
            ax[0] = math.copysign(ax[0], M[0, 2] + M[2, 0])
            ax[1] = math.copysign(ax[1], M[1, 2] + M[2, 1])
        n = math.sqrt(ax[0] ** 2 + ax[1] ** 2 + ax[2] ** 2)
        for r in range(3):
            e[3 + r] = ang * ax[r] / n
        return math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2), ang
    e[3], e[4], e[5] = f * vx, f * vy, f * vz
    return math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2), ang


@njit(cache=True, error_model="numpy")
def _solve6(M, b, x, A):
    """``x = M^-1 b`` (6x6) by Gaussian elimination with partial pivoting in the scratch ``A`` (6, 7);
    False (``x`` unset) when a pivot falls under 1e-13 of the largest entry (numerically singular)."""
    scale = 0.0
    for r in range(6):
        for c in range(6):
            A[r, c] = M[r, c]
            if abs(M[r, c]) > scale:
                scale = abs(M[r, c])
        A[r, 6] = b[r]
    if scale == 0.0:
        return False
    for k in range(6):
        p = k
        for r in range(k + 1, 6):
            if abs(A[r, k]) > abs(A[p, k]):
                p = r
        if abs(A[p, k]) <= 1e-13 * scale:
            return False
        if p != k:
            for c in range(k, 7):
                A[k, c], A[p, c] = A[p, c], A[k, c]
        for r in range(k + 1, 6):
            f = A[r, k] / A[k, k]
            for c in range(k, 7):
                A[r, c] -= f * A[k, c]
    for k in range(5, -1, -1):
        acc = A[k, 6]
        for c in range(k + 1, 6):
            acc -= A[k, c] * x[c]
        x[k] = acc / A[k, k]
    return True


@njit(cache=True, error_model="numpy")
def _smin(J, A, G, x, y):
    """Smallest singular value of ``J`` (6x6): ``1 / sqrt(largest eigenvalue of (J^T J)^-1)`` by 12
    steps of power iteration with :func:`_solve6`; 0 when ``J^T J`` is numerically singular."""
    for r in range(6):
        for c in range(6):
            acc = 0.0
            for m in range(6):
                acc += J[m, r] * J[m, c]
            G[r, c] = acc
    for r in range(6):
        x[r] = 1.0 + 0.1 * r
    lam = 0.0
    for _ in range(12):
        if not _solve6(G, x, y, A):
            return 0.0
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
def refine(W, axes, Tb, F, target, Q, max_iter, tol, out, res, smin):
    """Newton-refine every row of ``Q`` (K, 6) towards the TCP ``target`` (4x4) into ``out`` (K, 6);
    ``res`` (K, 2): position [m] and orientation [rad] residuals; ``smin`` (K,): smallest singular
    value of the Jacobian at the result."""
    T = np.empty((4, 4))
    J = np.empty((6, 6))
    e = np.empty(6)
    q = np.empty(6)
    qt = np.empty(6)
    dq = np.empty(6)
    g = np.empty(6)
    A = np.empty((6, 7))
    A2 = np.empty((6, 6))
    for n in range(Q.shape[0]):
        for j in range(6):
            q[j] = Q[n, j]
        fk_jac(W, axes, Tb, F, q, T, J)
        ep, eo = _error(T, target, e)
        err = ep + eo
        for it in range(max_iter):
            if ep <= tol and eo <= tol:
                break
            if not (err < 1e30) or (it >= 6 and err > 1e-2):  # a spurious candidate: give up early
                break
            if not _solve6(J, e, dq, A):  # (near) singular: damped least squares
                for r in range(6):
                    g[r] = 0.0
                    for c in range(6):
                        acc = 0.0
                        for m in range(6):
                            acc += J[m, r] * J[m, c]
                        A2[r, c] = acc + (1e-12 if r == c else 0.0)
                        g[r] += J[c, r] * e[c]
                if not _solve6(A2, g, dq, A):
                    break
            step = 1.0
            improved = False
            for _h in range(9):
                for j in range(6):
                    qt[j] = q[j] + step * dq[j]
                fk_jac(W, axes, Tb, F, qt, T, J)
                ep2, eo2 = _error(T, target, e)
                if ep2 + eo2 < err:
                    improved = True
                    break
                step *= 0.5
            if not improved:
                fk_jac(W, axes, Tb, F, q, T, J)
                ep, eo = _error(T, target, e)
                break
            for j in range(6):
                q[j] = qt[j]
            ep, eo, err = ep2, eo2, ep2 + eo2
        for j in range(6):
            out[n, j] = q[j]
        res[n, 0] = ep
        res[n, 1] = eo
        smin[n] = _smin(J, A, A2, g, dq) if ep <= 1e-9 and eo <= 1e-9 else 0.0


# ----------------------------------------------------------------------------- elimination (compiled)
#
# The compiled form of kr16kin.ik.elimination.candidates, with the eigenproblem replaced by the
# determinant it encodes: det(M0 + sin t M1 + cos t M2) (12 x 12, t the eigen joint's angle less
# its offset) is a trigonometric polynomial of degree 8 in t (Raghavan and Roth's degree-24
# polynomial in tan(t/2) less its factor (1 + x^2)^4). It is sampled at 17 angles (LU), its
# harmonics read by a DFT (checked at an 18th angle: a harmonic above 8 would alias), turned into
# a degree-16 polynomial in x = tan(u/2) (u = t shifted so that u = pi is the sample where |det|
# is largest: no root at infinity), and its roots found as eigenvalues of the balanced companion
# matrix (Francis double-shift QR, Numerical Recipes' balanc/hqr). Each real root's null vector
# (inverse iteration) gives the power-product joints, as in the eigenvector route.

N_SAMPLES = 17
_COS = np.cos(2.0 * np.pi * np.arange(N_SAMPLES) / N_SAMPLES)
_SIN = np.sin(2.0 * np.pi * np.arange(N_SAMPLES) / N_SAMPLES)
#: Roots whose angle has an imaginary part under this are candidates: near-double real roots of
#: near-degenerate arms split into complex pairs of about sqrt(rounding) (1.5e-3 at 1e-6 off).
IMAG_TOL = 0.02
#: Roots closer than this [rad] share one null-space computation (two vectors, separated by the shift structure).
CLUSTER_TOL = 2e-3
MAX_CANDIDATES = 48
#: status codes of :func:`candidates`
OK, RANK_DEFICIENT, SINGULAR_PENCIL, ALIASED, QR_FAILED = 0, 1, 2, 3, 4


@njit(cache=True, error_model="numpy")
def _line_rep(T, M):
    """15 x 15 action of the rigid motion ``T`` on line vectors (as :func:`kr16kin.ik.elimination.line_rep`)."""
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
def _inv_rigid(T, out):
    for r in range(3):
        for c in range(3):
            out[r, c] = T[c, r]
        out[r, 3] = -(T[0, r] * T[0, 3] + T[1, r] * T[1, 3] + T[2, r] * T[2, 3])
        out[3, r] = 0.0
    out[3, 3] = 1.0


@njit(cache=True, error_model="numpy")
def _mv(M, v, out):
    n, m = M.shape
    for r in range(n):
        acc = 0.0
        for c in range(m):
            acc += M[r, c] * v[c]
        out[r] = acc


@njit(cache=True, error_model="numpy")
def _lu(A, piv):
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
def _lu_solve(A, piv, b):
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
def _balance(a, n):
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
def _hqr(a, n, wr, wi):  # noqa: C901 - the classic routine, kept in its published shape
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
def _links(P, F, Twb, T, direction, X):
    """Loop links ``X`` (6, 4, 4) in loop order (see :class:`kr16kin.ik.elimination.Loop`)."""
    Tw = np.empty((4, 4))
    Ti = np.empty((4, 4))
    tmp = np.empty((4, 4))
    Xf = np.empty((6, 4, 4))
    for r in range(4):
        for c in range(4):
            acc = 0.0
            for m in range(4):
                acc += Twb[r, m] * T[m, c]
            Tw[r, c] = acc
    _inv_rigid(Tw, Ti)
    for k in range(5):
        Xf[k] = P[k + 1]
    for r in range(4):
        for c in range(4):
            acc = 0.0
            for m in range(4):
                acc += F[r, m] * Ti[m, c]
            tmp[r, c] = acc
    for r in range(4):
        for c in range(4):
            acc = 0.0
            for m in range(4):
                acc += tmp[r, m] * P[0, m, c]
            Xf[5, r, c] = acc
    if direction == 1:
        for k in range(6):
            X[k] = Xf[k]
    else:
        for k in range(6):
            _inv_rigid(Xf[(4 - k) % 6], X[k])


@njit(cache=True, error_model="numpy")
def _rot3(a, q, R):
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


@njit(cache=True, error_model="numpy")
def _read_bc(v, phi_b, phi_c):
    """Power-product joint angles from a monomial vector ``v`` (12,) ``x_b^i x_c^j`` (index 3 i + j)."""
    best, bi, bj = -1.0, 0, 0
    for i in range(3):
        for j in range(3):
            w = v[3 * i + j] ** 2 + v[3 * i + 3 + j] ** 2
            if w > best:
                best, bi, bj = w, i, j
    tb = 2.0 * math.atan2(v[3 * bi + 3 + bj], v[3 * bi + bj])
    best, bi, bj = -1.0, 0, 0
    for i in range(4):
        for j in range(2):
            w = v[3 * i + j] ** 2 + v[3 * i + j + 1] ** 2
            if w > best:
                best, bi, bj = w, i, j
    tc = 2.0 * math.atan2(v[3 * bi + bj + 1], v[3 * bi + bj])
    return tb + phi_b, tc + phi_c


@njit(cache=True, error_model="numpy")
def _null_vectors(S, k, Vout):
    """``k`` (<= 2) orthonormal vectors spanning the near-null space of ``S`` (12 x 12), by inverse
    iteration (2 sweeps) into ``Vout[:, :k]``."""
    A = S.copy()
    piv = np.empty(12, np.int64)
    _lu(A, piv)
    for i in range(k):
        for r in range(12):
            Vout[r, i] = math.sin(1.7 * r + 2.3 * i + 0.5)  # fixed start vectors
    b = np.empty(12)
    for _ in range(2):
        for i in range(k):
            for r in range(12):
                b[r] = Vout[r, i]
            _lu_solve(A, piv, b)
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
def _split2(V, out):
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
def candidates(P, F, Twb, T, form, K, Kinv, bc_map, basis, Qout):  # noqa: C901 - one straight derivation
    """Candidate joint vectors for the TCP target ``T`` into ``Qout`` (MAX_CANDIDATES, 6); returns
    ``(count, status)`` (status: OK or why the compiled route declined; the caller falls back to
    :func:`kr16kin.ik.elimination.candidates`).

    ``form`` = ``[direction, e, phi_b, phi_c, phi_e, joints(6)]``; ``K``/``Kinv`` (6, 3, 15, 15): the
    rotation bases of the loop axes (+ and -); ``bc_map`` (9, 9); ``basis`` (9, 17) complex: the
    coefficients of ``(1 + i x)^(2k) (1 + x^2)^(8 - k)``.
    """
    direction, e = int(form[0]), int(form[1])
    phi_b, phi_c, phi_e = form[2], form[3], form[4]
    X = np.empty((6, 4, 4))
    _links(P, F, Twb, T, direction, X)
    pos = np.empty(6, np.int64)
    for i in range(6):
        pos[i] = (e + i) % 6
    e0, e1, e2, e3, e4, e5 = pos[0], pos[1], pos[2], pos[3], pos[4], pos[5]
    L = np.empty((15, 15))
    Xi = np.empty((4, 4))
    f = np.zeros(15)
    # the line of the joint at e+3: through the origin of its frame, along its (loop) axis
    ax3 = K[e3, 1]  # K[.,1] is the skew matrix of the axis in the p x l block; read the axis from it
    f[3], f[4], f[5] = ax3[5, 4], ax3[3, 5], ax3[4, 3]
    f[14] = 1.0
    # left side
    w0 = np.empty(15)
    _line_rep(X[e2], L)
    _mv(L, f, w0)
    w1 = np.empty((3, 15))
    for c in range(3):
        _mv(K[e2, c], w0, w1[c])
    _line_rep(X[e1], L)
    w2 = np.empty((3, 15))
    for c in range(3):
        _mv(L, w1[c], w2[c])
    w3 = np.empty((3, 3, 15))
    for b in range(3):
        for c in range(3):
            _mv(K[e1, b], w2[c], w3[b, c])
    _line_rep(X[e0], L)
    w4 = np.empty((3, 3, 15))
    for b in range(3):
        for c in range(3):
            _mv(L, w3[b, c], w4[b, c])
    Pm = np.empty((3, 14, 9))
    tmp = np.empty(15)
    for a in range(3):
        for b in range(3):
            for c in range(3):
                _mv(K[e0, a], w4[b, c], tmp)
                for r in range(14):
                    Pm[a, r, 3 * b + c] = tmp[r]
    # right side
    _inv_rigid(X[e3], Xi)
    _line_rep(Xi, L)
    g0 = np.empty(15)
    _mv(L, f, g0)
    g1 = np.empty((3, 15))
    for b in range(3):
        _mv(Kinv[e4, b], g0, g1[b])
    _inv_rigid(X[e4], Xi)
    _line_rep(Xi, L)
    g2 = np.empty((3, 15))
    for b in range(3):
        _mv(L, g1[b], g2[b])
    _inv_rigid(X[e5], Xi)
    _line_rep(Xi, L)
    Qm = np.empty((14, 9))
    for a in range(3):
        for b in range(3):
            _mv(Kinv[e5, a], g2[b], tmp)
            _mv(L, tmp, w0)
            for r in range(14):
                Qm[r, 3 * a + b] = w0[r]
    for r in range(14):
        Pm[0, r, 0] -= Qm[r, 0]
    # Householder QR of Q8 = Qm[:, 1:]: Qf (14 x 14) orthogonal, R upper 8 x 8
    A = np.empty((14, 8))
    for r in range(14):
        for c in range(8):
            A[r, c] = Qm[r, c + 1]
    Qf = np.eye(14)
    v = np.empty(14)
    for k in range(8):
        nrm = 0.0
        for r in range(k, 14):
            nrm += A[r, k] ** 2
        nrm = math.sqrt(nrm)
        alpha = -nrm if A[k, k] >= 0 else nrm
        for r in range(14):
            v[r] = A[r, k] if r >= k else 0.0
        v[k] -= alpha
        vn = 0.0
        for r in range(k, 14):
            vn += v[r] ** 2
        if vn == 0.0:
            continue
        for c in range(k, 8):
            d = 0.0
            for r in range(k, 14):
                d += v[r] * A[r, c]
            d *= 2.0 / vn
            for r in range(k, 14):
                A[r, c] -= d * v[r]
        for r in range(14):
            d = 0.0
            for m in range(k, 14):
                d += Qf[r, m] * v[m]
            d *= 2.0 / vn
            for m in range(k, 14):
                Qf[r, m] -= d * v[m]
    rmax = 0.0
    rmin = 1e300
    for k in range(8):
        rmax = max(rmax, abs(A[k, k]))
        rmin = min(rmin, abs(A[k, k]))
    if not (rmin > 1e-9 * rmax):
        return 0, RANK_DEFICIENT
    # eliminated equations, trig form in the eigen joint: Et[b] (6 x 9), then the 12 x 12 M[b]
    ce, se = math.cos(phi_e), math.sin(phi_e)
    Sh = ((1.0, 0.0, 0.0), (0.0, ce, se), (0.0, -se, ce))
    M = np.zeros((3, 12, 12))
    Pt = np.empty((14, 9))
    NP = np.empty((6, 9))
    for b in range(3):
        for r in range(14):
            for j in range(9):
                Pt[r, j] = Sh[0][b] * Pm[0, r, j] + Sh[1][b] * Pm[1, r, j] + Sh[2][b] * Pm[2, r, j]
        for i in range(6):
            for j in range(9):
                acc = 0.0
                for r in range(14):
                    acc += Qf[r, 8 + i] * Pt[r, j]
                NP[i, j] = acc
        for i in range(6):
            for j in range(9):
                acc = 0.0
                for m in range(9):
                    acc += NP[i, m] * bc_map[m, j]
                M[b, i, j] = acc
                M[b, 6 + i, 3 + j] = acc
    # det(M0 + sin t M1 + cos t M2) at N_SAMPLES angles
    n = N_SAMPLES
    g = np.empty(n)
    hs = 0.0
    S = np.empty((12, 12))
    piv = np.empty(12, np.int64)
    for j in range(n):
        st, ct = _SIN[j], _COS[j]
        had = 1.0
        for r in range(12):
            rn = 0.0
            for c in range(12):
                S[r, c] = M[0, r, c] + st * M[1, r, c] + ct * M[2, r, c]
                rn += S[r, c] ** 2
            had *= math.sqrt(rn)
        hs = max(hs, had)
        g[j] = _lu(S, piv)
    gmax = 0.0
    jmax = 0
    for j in range(n):
        if abs(g[j]) > gmax:
            gmax, jmax = abs(g[j]), j
    if not (gmax > 1e-13 * hs):
        return 0, SINGULAR_PENCIL
    cr = np.zeros(9)
    ci = np.zeros(9)
    for k in range(9):
        for j in range(n):
            m = (j * k) % n
            cr[k] += g[j] * _COS[m]
            ci[k] -= g[j] * _SIN[m]
        cr[k] /= n
        ci[k] /= n
    # the degree bound (8) checked at one more angle, halfway between two samples: a harmonic above 8
    # would alias onto the ones read
    t = math.pi / n
    st, ct = math.sin(t), math.cos(t)
    for r in range(12):
        for c in range(12):
            S[r, c] = M[0, r, c] + st * M[1, r, c] + ct * M[2, r, c]
    gx = _lu(S, piv)
    pred = cr[0]
    for k in range(1, 9):
        pred += 2.0 * (cr[k] * math.cos(k * t) - ci[k] * math.sin(k * t))
    if abs(gx - pred) > 1e-7 * gmax:
        return 0, ALIASED
    # u = t - (t_jmax - pi): c'_k = c_k e^{i k (t_jmax - pi)}; p(x) = Re(c'_0 B_0 + 2 sum c'_k B_k)
    sh = 2.0 * math.pi * jmax / n - math.pi
    poly = np.zeros(17)
    for k in range(9):
        a, b = math.cos(k * sh), math.sin(k * sh)
        zr, zi = cr[k] * a - ci[k] * b, cr[k] * b + ci[k] * a
        f2 = 1.0 if k == 0 else 2.0
        for m in range(17):
            poly[m] += f2 * (zr * basis[k, m].real - zi * basis[k, m].imag)
    H = np.zeros((17, 17))
    for j in range(1, 17):
        H[1, j] = -poly[16 - j] / poly[16]
    for i in range(2, 17):
        H[i, i - 1] = 1.0
    wr = np.zeros(17)
    wi = np.zeros(17)
    _balance(H, 16)
    if not _hqr(H, 16, wr, wi):
        return 0, QR_FAILED
    # real roots -> angles t of the eigen joint (relative to phi_e), sorted, clustered
    ang = np.empty(16)
    nr = 0
    for i in range(1, 17):
        x, y = wr[i], wi[i]
        im = 0.5 * math.log((x * x + (1.0 + y) ** 2) / max(x * x + (1.0 - y) ** 2, 1e-300))
        if abs(im) < IMAG_TOL:
            ang[nr] = math.atan2(2.0 * x, 1.0 - x * x - y * y) + sh
            nr += 1
    ang[:nr] = np.sort(ang[:nr])
    count = 0
    V = np.empty((12, 2))
    V2 = np.empty((12, 2))
    th = np.empty(6)
    mb = np.empty(3)
    mc = np.empty(3)
    me = np.empty(3)
    rhs = np.empty(14)
    y = np.empty(14)
    Ra = np.empty((3, 3))
    G = np.empty((3, 3))
    G2 = np.empty((3, 3))
    axes = np.empty((6, 3))
    for k in range(6):
        axes[k, 0], axes[k, 1], axes[k, 2] = K[k, 1, 5, 4], K[k, 1, 3, 5], K[k, 1, 4, 3]
    for i in range(nr):
        # a root with a neighbour closer than CLUSTER_TOL (a double root, a complex pair, two
        # solutions sharing q_e) takes two null vectors, separated by the shift structure
        near = (i > 0 and ang[i] - ang[i - 1] < CLUSTER_TOL) or (i + 1 < nr and ang[i + 1] - ang[i] < CLUSTER_TOL)
        kk = 2 if near else 1
        t = ang[i]
        if i > 0 and t - ang[i - 1] < 1e-12:  # the conjugate of a complex pair: same real part, done
            continue
        st, ct = math.sin(t), math.cos(t)
        for r in range(12):
            for c in range(12):
                S[r, c] = M[0, r, c] + st * M[1, r, c] + ct * M[2, r, c]
        _null_vectors(S, kk, V)
        use = V
        if kk == 2 and _split2(V, V2):
            use = V2
        te = t + phi_e
        me[0], me[1], me[2] = 1.0, math.sin(te), math.cos(te)
        for n_v in range(kk):
            if count >= Qout.shape[0]:
                break
            tb, tc = _read_bc(use[:, n_v], phi_b, phi_c)
            mb[0], mb[1], mb[2] = 1.0, math.sin(tb), math.cos(tb)
            mc[0], mc[1], mc[2] = 1.0, math.sin(tc), math.cos(tc)
            for r in range(14):
                acc = 0.0
                for a in range(3):
                    for b in range(3):
                        for c in range(3):
                            acc += me[a] * Pm[a, r, 3 * b + c] * mb[b] * mc[c]
                rhs[r] = acc
            # least squares Q8 m = rhs: R m = (Qf^T rhs)[:8]
            for r in range(8):
                acc = 0.0
                for m in range(14):
                    acc += Qf[m, r] * rhs[m]
                y[r] = acc
            for r in range(7, -1, -1):
                acc = y[r]
                for c in range(r + 1, 8):
                    acc -= A[r, c] * y[c]
                y[r] = acc / A[r, r]
            th[e0], th[e1], th[e2] = te, tb, tc
            th[e5] = math.atan2(y[2], y[5])  # (a = 1, b = 0) and (a = 2, b = 0) of m54, less its leading 1
            th[e4] = math.atan2(y[0], y[1])
            # the joint at e+3 from the loop's rotation about its axis
            for r in range(3):
                for c in range(3):
                    G[r, c] = X[e3, r, c]
            for m in range(4, 9):
                kk2 = (e + m) % 6
                _rot3(axes[kk2], th[kk2], Ra)
                for r in range(3):
                    for c in range(3):
                        G2[r, c] = G[r, 0] * Ra[0, c] + G[r, 1] * Ra[1, c] + G[r, 2] * Ra[2, c]
                for r in range(3):
                    for c in range(3):
                        G[r, c] = G2[r, 0] * X[kk2, 0, c] + G2[r, 1] * X[kk2, 1, c] + G2[r, 2] * X[kk2, 2, c]
            a3 = axes[e3]
            # Rot(a, q) = G^T: sin q from its skew part, cos q from trace - a^T R a
            s = 0.5 * (a3[0] * (G[1, 2] - G[2, 1]) + a3[1] * (G[2, 0] - G[0, 2]) + a3[2] * (G[0, 1] - G[1, 0]))
            tr = G[0, 0] + G[1, 1] + G[2, 2]
            aRa = 0.0
            for r in range(3):
                for c in range(3):
                    aRa += a3[r] * G[c, r] * a3[c]
            th[e3] = math.atan2(s, 0.5 * (tr - aRa))
            for m in range(6):
                Qout[count, int(form[5 + m])] = th[m]
            count += 1
    return count, OK


@njit(cache=True, error_model="numpy")
def solutions(W, axes, Tb, Fc, P, F, Twb, T, form, K, Kinv, bc_map, basis, max_iter, tol, pos_tol, ori_tol, dup_tol,
              cand, out, res, smin, Qd, Rd, Sd):
    """One formulation's solutions of the TCP target ``T``, compiled end to end: the candidates of
    :func:`candidates`, each refined by :func:`refine` on the chain ``W, axes, Tb, Fc``, those
    within ``pos_tol``/``ori_tol`` kept and wrapped to (-pi, pi], duplicates merged as
    :func:`distinct` does (most accurate first: by the sum of the residuals, stable) and the
    survivors sorted by their angles (lexicographic, as ``numpy.lexsort`` on the columns).

    ``cand``, ``out`` (MAX_CANDIDATES, 6), ``res`` (MAX_CANDIDATES, 2), ``smin`` (MAX_CANDIDATES,):
    scratch; the ``k`` distinct solutions go to ``Qd[:k]``, their residuals to ``Rd[:k]``, the
    Jacobian's smallest singular value to ``Sd[:k]``. Returns ``(n_candidates, status,
    n_converged, k)``; with a status other than OK nothing else was done (the caller falls back
    to the eigenvector route).
    """
    n_c, status = candidates(P, F, Twb, T, form, K, Kinv, bc_map, basis, cand)
    if status != OK:
        return n_c, status, 0, 0
    refine(W, axes, Tb, Fc, T, cand[:n_c], max_iter, tol, out, res, smin)
    two_pi = 2.0 * math.pi
    m = 0
    for i in range(n_c):
        if res[i, 0] <= pos_tol and res[i, 1] <= ori_tol:
            for j in range(6):
                out[m, j] = math.pi - ((math.pi - out[i, j]) % two_pi)
            res[m, 0], res[m, 1], smin[m] = res[i, 0], res[i, 1], smin[i]
            m += 1
    order = np.argsort(res[:m, 0] + res[:m, 1], kind="mergesort")
    keep = np.empty(m, np.int64)
    k = distinct(out[:m], order, dup_tol, keep)
    for a in range(1, k):  # insertion sort of the kept rows, lexicographic
        x = keep[a]
        b = a - 1
        while b >= 0:
            y = keep[b]
            j = 0
            while j < 5 and out[y, j] == out[x, j]:
                j += 1
            if out[y, j] <= out[x, j]:
                break
            keep[b + 1] = y
            b -= 1
        keep[b + 1] = x
    for a in range(k):
        i = keep[a]
        for j in range(6):
            Qd[a, j] = out[i, j]
        Rd[a, 0], Rd[a, 1], Sd[a] = res[i, 0], res[i, 1], smin[i]
    return n_c, OK, m, k
