"""Real roots of a quartic (and of a cubic or quadratic), compiled scalar code: the polynomial
step of subproblems 5 and 6 (:mod:`.subproblems_cs`)."""

from __future__ import annotations

import cmath
import math

import numpy as np

from ...jit import njit

__all__ = ["quartic_roots", "quartic_roots_into"]


@njit(cache=True, error_model="numpy")
def _cbrt(z):
    return 0j if z == 0 else cmath.exp(cmath.log(z) / 3.0)


@njit(cache=True, error_model="numpy")
def quartic_roots_into(a4, a3, a2, a1, a0, cand, out):
    """The real roots of ``a4 x^4 + ... + a0`` into ``out`` (4,) (Ferrari in real arithmetic;
    a cubic by Cardano when ``a4`` vanishes relative to the others (1e-14), a quadratic below
    that), each real root polished by Newton steps that reduce ``|f|``; ``cand`` (4,) the caller's
    scratch for the unpolished roots. Returns their number."""
    scl = max(abs(a4), abs(a3), abs(a2), abs(a1), abs(a0))
    if not scl > 0.0:
        return 0
    if abs(a4) < 1e-14 * scl:
        ys = np.empty(4, np.complex128)
        m_roots = 0
        for i in range(_cubic(a3, a2, a1, a0, scl, ys)):
            if abs(ys[i].imag) <= 1e-6 * (1.0 + abs(ys[i].real)):
                cand[m_roots] = ys[i].real
                m_roots += 1
    else:
        m_roots = _ferrari(a4, a3, a2, a1, a0, cand)
    n = 0
    for i in range(m_roots):
        x = cand[i]
        if not abs(x) < 1e8:
            continue
        f = (((a4 * x + a3) * x + a2) * x + a1) * x + a0
        for _ in range(4):  # Newton polish, kept only while it reduces |f|
            df = ((4.0 * a4 * x + 3.0 * a3) * x + 2.0 * a2) * x + a1
            if df == 0.0:
                break
            xn = x - f / df
            fn = (((a4 * xn + a3) * xn + a2) * xn + a1) * xn + a0
            if not abs(fn) < abs(f):
                break
            x, f = xn, fn
        out[n] = x
        n += 1
    return n


@njit(cache=True, error_model="numpy")
def quartic_roots(a4, a3, a2, a1, a0, out):
    """:func:`quartic_roots_into` with its own scratch: the real roots of ``a4 x^4 + ... + a0`` into
    ``out`` (4,); returns their number."""
    return quartic_roots_into(a4, a3, a2, a1, a0, np.empty(4), out)


@njit(cache=True, error_model="numpy")
def _cubic(a3, a2, a1, a0, scl, ys):
    """Roots of ``a3 x^3 + a2 x^2 + a1 x + a0`` into ``ys`` (complex); returns how many."""
    if abs(a3) < 1e-14 * scl:
        if abs(a2) < 1e-14 * scl:
            if abs(a1) < 1e-14 * scl:
                return 0
            ys[0] = complex(-a0 / a1)
            return 1
        sq = cmath.sqrt(complex(a1 * a1 - 4.0 * a2 * a0))
        ys[0], ys[1] = (-a1 + sq) / (2.0 * a2), (-a1 - sq) / (2.0 * a2)
        return 2
    A, B, C = a2 / a3, a1 / a3, a0 / a3
    P = B - A * A / 3.0
    Q = 2.0 * A ** 3 / 27.0 - A * B / 3.0 + C
    sq = cmath.sqrt(complex(Q * Q / 4.0 + P ** 3 / 27.0))
    u = _cbrt(-Q / 2.0 + sq)
    if abs(u) < 1e-300:
        u = _cbrt(-Q / 2.0 - sq)
    w = complex(-0.5, math.sqrt(3.0) / 2.0)
    for kk in range(3):
        uk = u * w ** kk
        ys[kk] = (uk - P / (3.0 * uk) if abs(uk) > 1e-300 else 0j) - A / 3.0
    return 3


@njit(cache=True, error_model="numpy")
def _ferrari(a4, a3, a2, a1, a0, out):
    """Ferrari in real arithmetic: the real roots (and near-real ones, imaginary part under
    1e-6 (1 + |x|), taken at their real part) of ``a4 x^4 + ... + a0`` into ``out``; returns how
    many. The resolvent cubic's largest root ``m`` is positive when the depressed quartic has a
    linear term, which splits it into two real quadratics."""
    b, c, d, e = a3 / a4, a2 / a4, a1 / a4, a0 / a4
    p = c - 3.0 * b * b / 8.0
    q = d - b * c / 2.0 + b * b * b / 8.0
    r = e - b * d / 4.0 + b * b * c / 16.0 - 3.0 * b ** 4 / 256.0
    shift = b / 4.0
    n = 0
    # the resolvent m^3 + p m^2 + (p^2/4 - r) m - q^2/8 = 0: its largest real root
    A, B, C = p, p * p / 4.0 - r, -q * q / 8.0
    P = B - A * A / 3.0
    Q = 2.0 * A ** 3 / 27.0 - A * B / 3.0 + C
    D = Q * Q / 4.0 + P ** 3 / 27.0
    if D > 0.0:
        sd = math.sqrt(D)
        u, v = -Q / 2.0 + sd, -Q / 2.0 - sd
        t = math.copysign(abs(u) ** (1.0 / 3.0), u) + math.copysign(abs(v) ** (1.0 / 3.0), v)
    elif P < 0.0:
        arg = min(1.0, max(-1.0, (3.0 * Q / (2.0 * P)) * math.sqrt(-3.0 / P)))
        t = 2.0 * math.sqrt(-P / 3.0) * math.cos(math.acos(arg) / 3.0)
    else:
        t = 0.0
    m = t - A / 3.0
    for _ in range(2):  # polish the resolvent's root
        f = ((m + A) * m + B) * m + C
        df = (3.0 * m + 2.0 * A) * m + B
        if df == 0.0:
            break
        m -= f / df
    if m > 1e-300 and abs(q) > 0.0:
        s = math.sqrt(2.0 * m)
        for k in range(2):
            sg = 1.0 if k == 0 else -1.0
            disc = -2.0 * p - 2.0 * m - sg * 2.0 * q / s
            for j in range(2):
                y = (sg * s + (1.0 if j == 0 else -1.0) * math.sqrt(max(disc, 0.0))) / 2.0
                if disc >= 0.0 or math.sqrt(-disc) / 2.0 <= 1e-6 * (1.0 + abs(y - shift)):
                    out[n] = y - shift
                    n += 1
                    if disc < 0.0:
                        break  # a near-double root: once
        return n
    disc = p * p - 4.0 * r  # biquadratic: y^2 = z, z^2 + p z + r = 0
    if disc < 0.0 and math.sqrt(-disc) / 2.0 > 1e-6 * (1.0 + abs(p)):
        return 0
    for k in range(2):
        z = (-p + (1.0 if k == 0 else -1.0) * math.sqrt(max(disc, 0.0))) / 2.0
        if z >= -1e-12 * (1.0 + abs(p)):
            y = math.sqrt(max(z, 0.0))
            out[n] = y - shift
            out[n + 1] = -y - shift
            n += 2
    return n
