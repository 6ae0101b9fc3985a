"""Compiled (numba) elimination of the general 6R solver: the candidates of one formulation for one pose.

:func:`candidates` is the compiled form of :func:`kr16kin.ik.general.elimination.candidates` (the
comment below says how); :mod:`.kernels` refines and merges them. Compiled on first use and
cached on disk (``cache=True``, :mod:`kr16kin.jit`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ...jit import njit
from ...tolerances import TOL
from ..chain_kernels import CHAIN
from .eigen import balance, hqr, null_vectors, polish_roots, poly_roots, split2
from .linalg import det, inv_rigid, line_apply, loop_links, mv_rot, rot3

if TYPE_CHECKING:
    from ...chain.model import Arm as Robot

__all__ = ["GENERAL", "general_constants", "candidates", "MAX_CANDIDATES", "N_SAMPLES", "OK", "RANK_DEFICIENT", "SINGULAR_PENCIL", "ALIASED", "QR_FAILED"]

#: The general solver's constants: the chain (:data:`kr16kin.ik.chain_kernels.CHAIN`), then every tolerance.
GENERAL = CHAIN.extend("general", **{k: () for k in TOL.fields()})
_G = GENERAL.at


def general_constants(robot: Robot) -> NDArray[np.float64]:
    """The :data:`GENERAL` vector of ``robot`` (TCP with its tool frame)."""
    return GENERAL.pack(W=robot.joint_table.rodrigues, axes=robot.joint_axes, Tb=robot.T_base_world,
                        F=robot.T_last_joint_tip @ robot.tool, **TOL.fields())


# ----------------------------------------------------------------------------- elimination (compiled)
#
# The compiled form of kr16kin.ik.general.elimination.candidates, with the eigenproblem replaced by the
# determinant it encodes: det(M0 + sin t M1 + cos t M2) (12 x 12, t the eigen joint's angle less
# its offset) is a trigonometric polynomial of degree 8 in t (Raghavan and Roth's degree-24
# polynomial in tan(t/2) less its factor (1 + x^2)^4). It is sampled at 17 angles (LU), its
# harmonics read by a DFT (checked at an 18th angle: a harmonic above 8 would alias), turned into
# a degree-16 polynomial in x = tan(u/2) (u = t shifted so that u = pi is the sample where |det|
# is largest: no root at infinity), and its roots found by Laguerre's method with deflation
# (eigen.poly_roots, then two Newton steps each on the polynomial itself), or, when a root does not converge there, as eigenvalues of the balanced
# companion matrix (Francis double-shift QR, Numerical Recipes' balanc/hqr). Each real root's null vector
# (inverse iteration) gives the power-product joints, as in the eigenvector route.

N_SAMPLES = 17
_COS = np.cos(2.0 * np.pi * np.arange(N_SAMPLES) / N_SAMPLES)
_SIN = np.sin(2.0 * np.pi * np.arange(N_SAMPLES) / N_SAMPLES)
MAX_CANDIDATES = 48
#: status codes of :func:`candidates`
OK, RANK_DEFICIENT, SINGULAR_PENCIL, ALIASED, QR_FAILED = 0, 1, 2, 3, 4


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
def _pencil_at(M, st, ct, S):
    """``S = M0 + st M1 + ct M2`` (12 x 12) from the 6 x 9 block that ``M`` holds twice (rows 0-5 at columns
    0-8, rows 6-11 at columns 3-11: the equations and their products with ``x_b``), zeros elsewhere."""
    for i in range(6):
        for j in range(9):
            v = M[0, i, j] + st * M[1, i, j] + ct * M[2, i, j]
            S[i, j] = v
            S[6 + i, 3 + j] = v
        for j in range(3):
            S[i, 9 + j] = 0.0
            S[6 + i, j] = 0.0


@njit(cache=True, error_model="numpy")
def _panel(W):
    """Gaussian elimination with partial pivoting of the first 3 columns of ``W`` (6 x 9, destroyed): the
    product of the pivots with the sign of the row swaps (0 at an exactly zero pivot); rows 3-5, columns
    3-8 are then the rows of the Schur complement."""
    d = 1.0
    for k in range(3):
        p = k
        for r in range(k + 1, 6):
            if abs(W[r, k]) > abs(W[p, k]):
                p = r
        if p != k:
            d = -d
            for c in range(k, 9):
                W[k, c], W[p, c] = W[p, c], W[k, c]
        a = W[k, k]
        if a == 0.0:
            return 0.0
        d *= a
        for r in range(k + 1, 6):
            f = W[r, k] / a
            for c in range(k + 1, 9):
                W[r, c] -= f * W[k, c]
    return d


@njit(cache=True, error_model="numpy")
def _pencil_det(M, st, ct, Wt, Wb, Z):
    """``det(M0 + st M1 + ct M2)`` (the 12 x 12 of :func:`_pencil_at`) by its block structure: columns 0-2
    are non-zero in rows 0-5 only, columns 9-11 in rows 6-11 only, so each half eliminates its own three
    (:func:`_panel`, scratch ``Wt``, ``Wb`` (6 x 9)) and the 6 x 6 Schur complement of columns 3-8 (``Z``)
    remains: the dense elimination with the columns in the order 0-2, 9-11, 3-8 (an even permutation),
    less its multiplications by zero. The rows taken in the order (pivot rows of the top half, of the
    bottom half, the other rows of each) are an odd permutation: hence the sign."""
    for i in range(6):
        for j in range(9):
            v = M[0, i, j] + st * M[1, i, j] + ct * M[2, i, j]
            Wt[i, j] = v  # row i: columns 0-2, then 3-8
            if j < 6:
                Wb[i, 3 + j] = v  # row 6 + i: columns 3-8 ...
            else:
                Wb[i, j - 6] = v  # ... and 9-11 first
    d = _panel(Wt)
    if d == 0.0:
        return 0.0
    d *= _panel(Wb)
    if d == 0.0:
        return 0.0
    for i in range(3):
        for j in range(6):
            Z[i, j] = Wt[3 + i, 3 + j]
            Z[3 + i, j] = Wb[3 + i, 3 + j]
    return -d * det(Z)


@njit(cache=True, error_model="numpy")
def candidates(c, args, T, Qout, cgroup, groups):  # noqa: C901 - one straight derivation
    """Candidate joint vectors for the TCP target ``T`` into ``Qout`` (MAX_CANDIDATES, 6); returns
    ``(count, status, n_groups)`` (status: OK or why the compiled route declined; the caller falls back to
    :func:`kr16kin.ik.general.elimination.candidates`).

    Root groups: the near-real roots (a complex pair as two) sorted by their angle ``t`` (the eigen
    joint's less its offset ``phi_e``), in runs whose neighbours are closer than ``TOL.general_cluster``
    (the roots that take two null vectors). ``groups[g] = (first t, last t, roots)`` for the
    ``n_groups`` runs; ``cgroup[i] = (the run of candidate i's root, 0 or 1)``: 1 for the second
    candidate of a root that takes two (the one whose vector is farther from the null space of the
    pencil at the root).

    ``c``: the :data:`GENERAL` constants (the elimination's tolerances ``TOL.general_*``);
    ``args`` = ``(P, F, Twb, form, K, Kinv, bc_map, basis)``: the loop's placements ``P`` (6, 4, 4), its
    last-joint-to-TCP ``F`` and world-to-base ``Twb`` (4, 4); ``form`` = ``[direction, e, phi_b,
    phi_c, phi_e, joints(6)]``; ``K``/``Kinv`` (6, 3, 15, 15): the
    rotation bases of the loop axes (+ and -); ``bc_map`` (9, 9); ``basis`` (9, 17) complex: the
    coefficients of ``(1 + i x)^(2k) (1 + x^2)^(8 - k)``.
    """
    P, F, Twb, form, K, Kinv, bc_map, basis = args
    imag_tol, rank_tol, cluster_tol = c[_G.tol_general_imag], c[_G.tol_general_rank], c[_G.tol_general_cluster]
    direction, e = int(form[0]), int(form[1])
    phi_b, phi_c, phi_e = form[2], form[3], form[4]
    X = np.empty((6, 4, 4))
    loop_links(P, F, Twb, T, direction, X)
    pos = np.empty(6, np.int64)
    for i in range(6):
        pos[i] = (e + i) % 6
    e0, e1, e2, e3, e4, e5 = pos[0], pos[1], pos[2], pos[3], pos[4], pos[5]
    Xi = np.empty((4, 4))
    f = np.zeros(15)
    # the line of the joint at e+3: through the origin of its frame, along its (loop) axis
    ax3 = K[e3, 1]  # K[.,1] is the skew matrix of the axis in the p x l block; read the axis from it
    f[3], f[4], f[5] = ax3[5, 4], ax3[3, 5], ax3[4, 3]
    f[14] = 1.0
    # left side (line_apply: line_rep(X) @ v; mv_rot: a rotation part's product, both sparse)
    w0 = np.empty(15)
    line_apply(X[e2], f, w0)
    w1 = np.empty((3, 15))
    for c in range(3):
        mv_rot(K[e2, c], w0, w1[c])
    w2 = np.empty((3, 15))
    for c in range(3):
        line_apply(X[e1], w1[c], w2[c])
    w3 = np.empty((3, 3, 15))
    for b in range(3):
        for c in range(3):
            mv_rot(K[e1, b], w2[c], w3[b, c])
    w4 = np.empty((3, 3, 15))
    for b in range(3):
        for c in range(3):
            line_apply(X[e0], w3[b, c], w4[b, c])
    Pm = np.empty((3, 14, 9))
    tmp = np.empty(15)
    for a in range(3):
        for b in range(3):
            for c in range(3):
                mv_rot(K[e0, a], w4[b, c], tmp)
                for r in range(14):
                    Pm[a, r, 3 * b + c] = tmp[r]
    # right side
    inv_rigid(X[e3], Xi)
    g0 = np.empty(15)
    line_apply(Xi, f, g0)
    g1 = np.empty((3, 15))
    for b in range(3):
        mv_rot(Kinv[e4, b], g0, g1[b])
    inv_rigid(X[e4], Xi)
    g2 = np.empty((3, 15))
    for b in range(3):
        line_apply(Xi, g1[b], g2[b])
    inv_rigid(X[e5], Xi)
    Qm = np.empty((14, 9))
    for a in range(3):
        for b in range(3):
            mv_rot(Kinv[e5, a], g2[b], tmp)
            line_apply(Xi, tmp, w0)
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
    if not (rmin > rank_tol * rmax):
        return 0, RANK_DEFICIENT, 0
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
    # det(M0 + sin t M1 + cos t M2) at N_SAMPLES angles; hs: Hadamard's bound on |det| at every t, by
    # |M0_r + sin t M1_r + cos t M2_r| <= |M0_r| + sqrt(|M1_r|^2 + |M2_r|^2) for each row r
    n = N_SAMPLES
    g = np.empty(n)
    hs = 1.0
    for r in range(12):
        n0 = n1 = n2 = 0.0
        for c in range(12):
            n0 += M[0, r, c] ** 2
            n1 += M[1, r, c] ** 2
            n2 += M[2, r, c] ** 2
        hs *= math.sqrt(n0) + math.sqrt(n1 + n2)
    S = np.empty((12, 12))
    Wt = np.empty((6, 9))
    Wb = np.empty((6, 9))
    Z = np.empty((6, 6))
    for j in range(n):
        g[j] = _pencil_det(M, _SIN[j], _COS[j], Wt, Wb, Z)
    gmax = 0.0
    jmax = 0
    for j in range(n):
        if abs(g[j]) > gmax:
            gmax, jmax = abs(g[j]), j
    if not (gmax > 1e-13 * hs):
        return 0, SINGULAR_PENCIL, 0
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
    gx = _pencil_det(M, math.sin(t), math.cos(t), Wt, Wb, Z)
    pred = cr[0]
    for k in range(1, 9):
        pred += 2.0 * (cr[k] * math.cos(k * t) - ci[k] * math.sin(k * t))
    if abs(gx - pred) > 1e-7 * gmax:
        return 0, ALIASED, 0
    # u = t - (t_jmax - pi): c'_k = c_k e^{i k (t_jmax - pi)}; p(x) = Re(c'_0 B_0 + 2 sum c'_k B_k)
    sh = 2.0 * math.pi * jmax / n - math.pi
    poly = np.zeros(17)
    for k in range(9):
        a, b = math.cos(k * sh), math.sin(k * sh)
        zr, zi = cr[k] * a - ci[k] * b, cr[k] * b + ci[k] * a
        f2 = 1.0 if k == 0 else 2.0
        for m in range(17):
            poly[m] += f2 * (zr * basis[k, m].real - zi * basis[k, m].imag)
    wr = np.zeros(17)
    wi = np.zeros(17)
    if poly_roots(poly, 16, wr, wi):
        polish_roots(poly, 16, wr, wi)
    else:  # a root Laguerre did not converge to: the companion's eigenvalues
        H = np.zeros((17, 17))
        for j in range(1, 17):
            H[1, j] = -poly[16 - j] / poly[16]
        for i in range(2, 17):
            H[i, i - 1] = 1.0
        balance(H, 16)
        if not hqr(H, 16, wr, wi):
            return 0, QR_FAILED, 0
    # real roots -> angles t of the eigen joint (relative to phi_e), sorted, clustered
    ang = np.empty(16)
    nr = 0
    for i in range(1, 17):
        x, y = wr[i], wi[i]
        im = 0.5 * math.log((x * x + (1.0 + y) ** 2) / max(x * x + (1.0 - y) ** 2, 1e-300))
        if abs(im) < imag_tol:
            ang[nr] = math.atan2(2.0 * x, 1.0 - x * x - y * y) + sh
            nr += 1
    ang[:nr] = np.sort(ang[:nr])
    root_group = np.empty(16, np.int64)
    ng = 0
    for i in range(nr):
        if i == 0 or not (ang[i] - ang[i - 1] < cluster_tol):
            groups[ng, 0], groups[ng, 2] = ang[i], 0.0
            ng += 1
        groups[ng - 1, 1] = ang[i]
        groups[ng - 1, 2] += 1.0
        root_group[i] = ng - 1
    count = 0
    V = np.empty((12, 2))
    V2 = np.empty((12, 2))
    th = np.empty(6)
    mb = np.empty(3)
    mc = np.empty(3)
    Pe = np.empty((14, 9))
    mbc = np.empty(9)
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
        near = (i > 0 and ang[i] - ang[i - 1] < cluster_tol) or (i + 1 < nr and ang[i + 1] - ang[i] < cluster_tol)
        kk = 2 if near else 1
        t = ang[i]
        if i > 0 and t - ang[i - 1] < 1e-12:  # the conjugate of a complex pair: same real part, done
            continue
        _pencil_at(M, math.sin(t), math.cos(t), S)
        null_vectors(S, kk, V)
        use = V
        if kk == 2 and split2(V, V2):
            use = V2
        te = t + phi_e
        se, ce = math.sin(te), math.cos(te)
        for r in range(14):  # sum_a m_a(q_e) Pm[a]: the left side's 14 x 9 at this root
            for j in range(9):
                Pe[r, j] = Pm[0, r, j] + se * Pm[1, r, j] + ce * Pm[2, r, j]
        first = 0
        if kk == 2:  # the vector nearer the null space of M(t) first (the root's own solution, where roots are distinct)
            r0 = r1 = 0.0
            for r in range(12):
                a0 = a1 = 0.0
                for c in range(12):
                    a0 += S[r, c] * use[c, 0]
                    a1 += S[r, c] * use[c, 1]
                r0 += a0 * a0
                r1 += a1 * a1
            n0 = n1 = 0.0
            for c in range(12):
                n0 += use[c, 0] ** 2
                n1 += use[c, 1] ** 2
            if r1 * n0 < r0 * n1:
                first = 1
        for i_v in range(kk):
            if count >= Qout.shape[0]:
                break
            n_v = first if i_v == 0 else 1 - first
            tb, tc = _read_bc(use[:, n_v], phi_b, phi_c)
            mb[0], mb[1], mb[2] = 1.0, math.sin(tb), math.cos(tb)
            mc[0], mc[1], mc[2] = 1.0, math.sin(tc), math.cos(tc)
            for b in range(3):
                for c in range(3):
                    mbc[3 * b + c] = mb[b] * mc[c]
            for r in range(14):
                acc = 0.0
                for j in range(9):
                    acc += Pe[r, j] * mbc[j]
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
                rot3(axes[kk2], th[kk2], Ra)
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
            cgroup[count, 0], cgroup[count, 1] = root_group[i], i_v
            count += 1
    return count, OK, ng
