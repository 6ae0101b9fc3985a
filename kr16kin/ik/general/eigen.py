"""The eigenproblem of the general 6R solver's elimination, compiled (numba): what its kernels call in-line.

The roots of the elimination's polynomial (degree 16): by Laguerre's method with deflation
(:func:`poly_roots`, about half the time of the companion matrix's eigenvalues), and, when a root
does not converge there, as the eigenvalues of the companion matrix (Numerical Recipes'
``balanc``/``hqr``: balancing, then Francis double-shift QR); near-null
vectors by inverse iteration (:func:`.linalg.lu`) and their separation by the monomials' shift
structure. Compiled on first use and cached on disk (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import njit
from .linalg import lu, lu_solve

__all__ = ["balance", "hqr", "laguerre", "poly_roots", "polish_roots", "null_vectors", "split2"]

#: Numerical Recipes' fractional steps (every 10th Laguerre step) that break a limit cycle.
_FRAC = np.array([0.5, 0.25, 0.75, 0.13, 0.38, 0.62, 0.88, 1.0])


@njit(cache=True, error_model="numpy")
def laguerre(a, m):
    """A root of the real polynomial ``a[0..m]`` (``a[m]`` its leading coefficient) by Laguerre's method
    from 0 (Numerical Recipes' ``laguer``: at most 80 steps, a fractional step every 10th); returns
    ``(root, converged)``: converged when the value is within its rounding bound (``sum |a_j| |x|^j``
    times the unit roundoff: the a priori bound of Horner's rule, in real arithmetic, where
    ``laguer`` takes the moduli of the partial sums), or the step within 1e-15 of the root."""
    x = 0j
    for it in range(1, 81):
        b = complex(a[m], 0.0)
        err = abs(a[m])
        d = 0j
        f = 0j
        abx = abs(x)
        for j in range(m - 1, -1, -1):  # p, p' and p''/2 by Horner, with the bound on p's rounding
            f = x * f + d
            d = x * d + b
            b = x * b + a[j]
            err = abs(a[j]) + abx * err
        if abs(b) <= 1.1e-16 * err:
            return x, True
        g = d / b
        g2 = g * g
        h = g2 - 2.0 * f / b
        sq = np.sqrt((m - 1) * (m * h - g2))
        gp, gm = g + sq, g - sq
        abp, abm = abs(gp), abs(gm)
        if abp < abm:
            gp = gm
        if max(abp, abm) > 0.0:
            dx = m / gp
        else:
            dx = (1.0 + abx) * complex(math.cos(it), math.sin(it))
        x1 = x - dx
        if x == x1 or abs(dx) <= 1e-15 * abs(x):
            return x1, True
        x = x1 if it % 10 else x - _FRAC[(it // 10) % 8] * dx
    return x, False


@njit(cache=True, error_model="numpy")
def poly_roots(poly, n, wr, wi):
    """The ``n`` roots of the real polynomial ``poly[0..n]`` (``poly[k]``: the coefficient of ``x^k``,
    ``poly[n] != 0``) into ``wr[1..n]``, ``wi[1..n]`` (1-based, as :func:`hqr`): Laguerre's method
    (:func:`laguerre`) from 0, each root deflated (a real root by ``x - r``, a complex one with its
    conjugate by the real quadratic), smallest first (stable forward deflation); the last two by
    the quadratic formula. False when a root did not converge (the caller then takes :func:`hqr`)."""
    a = np.empty(n + 1)
    for k in range(n + 1):
        a[k] = poly[k] / poly[n]
    j, cnt = n, 0
    while j >= 1:
        if j == 1:
            wr[cnt + 1], wi[cnt + 1] = -a[0] / a[1], 0.0
            return True
        if j == 2:
            p, q = a[1], a[0]
            disc = 0.25 * p * p - q
            if disc >= 0.0:
                s = -0.5 * p - math.copysign(math.sqrt(disc), p)
                wr[cnt + 1], wr[cnt + 2] = s, (q / s if s != 0.0 else 0.0)
                wi[cnt + 1] = wi[cnt + 2] = 0.0
            else:
                wr[cnt + 1] = wr[cnt + 2] = -0.5 * p
                wi[cnt + 1], wi[cnt + 2] = -math.sqrt(-disc), math.sqrt(-disc)
            return True
        x, ok = laguerre(a, j)
        if not ok:
            return False
        if abs(x.imag) <= 1e-10 * abs(x.real) + 1e-300:  # real (a pair this close is a double root): divide by (x - r)
            r, b = x.real, a[j]
            for k in range(j - 1, -1, -1):
                c = a[k]
                a[k] = b
                b = r * b + c
            wr[cnt + 1], wi[cnt + 1] = r, 0.0
            cnt += 1
            j -= 1
        else:  # with its conjugate: divide by x^2 + s x + t (a[j] stays 1, the quotient shifts down)
            s, t = -2.0 * x.real, x.real * x.real + x.imag * x.imag
            q1 = q2 = 0.0  # the quotient's q[k + 1], q[k + 2] while q[k] is formed, q[k] kept in a[k + 2]
            for k in range(j - 2, -1, -1):
                q0 = a[k + 2] - s * q1 - t * q2
                a[k + 2] = q0
                q1, q2 = q0, q1
            for k in range(j - 1):
                a[k] = a[k + 2]
            wr[cnt + 1], wi[cnt + 1] = x.real, -abs(x.imag)
            wr[cnt + 2], wi[cnt + 2] = x.real, abs(x.imag)
            cnt += 2
            j -= 2
    return True


@njit(cache=True, error_model="numpy")
def polish_roots(poly, n, wr, wi):
    """Two Newton steps on the polynomial itself for each root of :func:`poly_roots` (the deflated
    polynomials lose accuracy on roots of wide-ranging size), a step kept only when it moves the root
    by less than 0.3 times its distance to the nearest other root (never onto a neighbour); the
    lower root of a complex pair is the conjugate of the upper one."""
    for i in range(1, n + 1):
        if wi[i] < 0.0:
            continue
        x0 = complex(wr[i], wi[i])
        sep = 1e300
        for k in range(1, n + 1):
            if k != i:
                sep = min(sep, abs(x0 - complex(wr[k], wi[k])))
        x = x0
        for _ in range(2):
            b = complex(poly[n], 0.0)
            d = 0j
            for j in range(n - 1, -1, -1):
                d = x * d + b
                b = x * b + poly[j]
            if d == 0j:
                break
            x = x - b / d
        if abs(x - x0) < 0.3 * sep:
            wr[i], wi[i] = x.real, x.imag if wi[i] != 0.0 else 0.0
            if wi[i] != 0.0 and i > 1 and wi[i - 1] < 0.0:
                wr[i - 1], wi[i - 1] = x.real, -x.imag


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
