"""Raghavan-Roth elimination for any 6R chain: one pose -> candidate joint vectors (all real roots).

The general 6R inverse problem (Raghavan and Roth 1993, "Inverse kinematics of the general 6R
manipulator and related linkages", ASME J. Mech. Des. 115; in the numerically robust form of
Manocha and Canny 1994, "Efficient inverse kinematics for general 6R manipulators", IEEE TRA
10(5)) reduces to a 12x12 quadratic matrix polynomial in the tangent of the half angle of one
joint, solved as a 24x24 (generalised) eigenvalue problem. This module builds that problem
numerically from the robot's joint table, with no symbolic algebra, and reads the joints back.

Frames and the loop. With ``P_k`` the placement of joint ``k`` in its parent (4x4), ``R_k`` its
rotation about its unit axis ``a_k``, ``F`` the last joint's frame to the TCP and ``T_w`` the
target in the model's world frame, the chain ``P_1 R_1 ... P_6 R_6 F = T_w`` is the loop::

    R_1 X_1 R_2 X_2 ... R_6 X_6 = I,   X_k = P_{k+1} (k < 6),   X_6 = F T_w^-1 P_1

or its inverse (``direction=-1``: rotations ``Rot(-a_k, q_k)`` in reverse order, links inverted).

A *formulation* ``(direction, e)`` takes loop positions ``e`` (the eigen joint), ``e+1, e+2``
(the power-product joints), ``e+3`` (the line joint), ``e+4, e+5`` (the eliminated joints),
indices mod 6. The axis of joint ``e+3`` is a line that does not move with ``q_{e+3}``; written
in the frame just before ``R_e`` it is, both ways round the loop::

    R_e X_e R_{e+1} X_{e+1} R_{e+2} X_{e+2} . line  =  X_{e+5}^-1 R_{e+5}^-1 X_{e+4}^-1 R_{e+4}^-1 X_{e+3}^-1 . line

The 14 Raghavan-Roth quantities of a line with point ``p`` and unit direction ``l``,
``f = [p, l, p.p, p.l, p x l, (p.p) l - 2 (p.l) p]`` with a trailing 1, transform *linearly*
under a rigid motion ``(R, t)`` (a 15x15 matrix, :func:`line_rep`, whose entries are linear in
those of ``R``). This is the reason for Raghavan and Roth's degree bounds, and it gives the
matrices directly: each rotation contributes ``K0 + sin q K1 + cos q K2``, so the left side is
``P(q_e) . m(q_{e+1}) (x) m(q_{e+2})`` and the right ``Q . m(q_{e+5}) (x) m(q_{e+4})`` with
``m(q) = (1, sin q, cos q)``, ``P`` linear in ``m(q_e)``, ``Q`` constant (14 x 9 each, exact).

Steps of :func:`candidates`:

1. ``Q`` without its constant column (14 x 8) is eliminated by its left null space (SVD): 6
   equations (more when ``Q`` is rank deficient) in the 9 products of ``m(q_{e+1}), m(q_{e+2})``
   with coefficients linear in ``m(q_e)``;
2. half-angle substitution ``x = tan((q - phi)/2)`` on the three joints, with random offsets
   ``phi`` (a root at ``q = phi + pi`` would be at infinity: the offsets make that a null set,
   and the eigen joint's offset is chosen per pose to keep the leading matrix well
   conditioned); the equations and their products with ``x_{e+1}`` give the 12 x 12
   ``A x_e^2 + B x_e + C`` acting on the monomials ``x_{e+1}^i x_{e+2}^j`` (i <= 3, j <= 2);
3. its companion linearisation: the standard 24 x 24 eigenproblem of ``-A^-1 [C, B]`` when ``A``
   is well conditioned, else the generalised one (QZ) on the pencil;
4. every (near-)real eigenvalue gives ``q_e``; its eigenvector (a basis of the eigenspace when
   eigenvalues cluster, separated by the shift structure of the monomials) gives
   ``q_{e+1}, q_{e+2}``; a least-squares solve of the 14 equations gives ``q_{e+4}, q_{e+5}``;
   the closure's rotation about ``a_{e+3}`` gives ``q_{e+3}``.

The candidates are approximations (typically 1e-12, worse near degenerate geometry) and may
include spurious ones: the solver refines each by Newton steps on the exact model and keeps only
those that converge (:mod:`kr16kin.ik.general.solver`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from ...tolerances import TOL

__all__ = ["Loop", "Formulation", "line_rep", "line_vector", "rotation_bases", "conditioned_pencil", "candidates",
           "FORMULATIONS"]

#: Every ``(direction, e)``.
FORMULATIONS: tuple[tuple[int, int], ...] = tuple((d, e) for d in (1, -1) for e in range(6))

#: ``m(q) (1 + x^2) = H^T (1, x, x^2)`` for ``m = (1, sin, cos)``, ``x = tan(q/2)``: row a of ``H`` holds
#: the monomial coefficients of basis function a.
_H = np.array([[1.0, 0.0, 1.0], [0.0, 2.0, 0.0], [1.0, 0.0, -1.0]])
_HH = np.kron(_H, _H)
#: Thresholds of the elimination (:class:`kr16kin.tolerances.Tolerances`): complex roots, rank, clusters.
IMAG_TOL, RANK_TOL, CLUSTER_TOL = TOL.general_imag, TOL.general_rank, TOL.general_cluster


def _basis() -> NDArray[np.complex128]:
    """(9, 17) coefficients (ascending powers of x) of ``(1 + i x)^(2k) (1 + x^2)^(8 - k)``, k = 0..8:
    ``(1 + x^2)^8 e^{i k t}`` for ``x = tan(t/2)``."""
    P = np.polynomial.polynomial
    out = np.zeros((9, 17), complex)
    for k in range(9):
        c = P.polymul(P.polypow([1.0, 1j], 2 * k), P.polypow([1.0, 0.0, 1.0], 8 - k))
        out[k, :len(c)] = c
    return out


_BASIS = _basis()


def _skew(t: NDArray) -> NDArray:
    return np.array([[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]])


def line_vector(p: NDArray, l: NDArray) -> NDArray[np.float64]:
    """``[p, l, p.p, p.l, p x l, (p.p) l - 2 (p.l) p, 1]`` (15,) of the line through ``p`` along unit ``l``."""
    pp, pl = p @ p, p @ l
    return np.concatenate([p, l, [pp, pl], np.cross(p, l), pp * l - 2.0 * pl * p, [1.0]])


def line_rep(T: NDArray) -> NDArray[np.float64]:
    """The 15 x 15 matrix of the rigid motion ``T`` (4x4) acting on :func:`line_vector`:
    ``line_vector(R p + t, R l) = line_rep(T) @ line_vector(p, l)``; a homomorphism."""
    R, t = T[:3, :3], T[:3, 3]
    S = _skew(t)
    M = np.zeros((15, 15))
    M[0:3, 0:3] = R
    M[0:3, 14] = t
    M[3:6, 3:6] = R
    M[6, 0:3] = 2.0 * t @ R
    M[6, 6] = 1.0
    M[6, 14] = t @ t
    M[7, 3:6] = t @ R
    M[7, 7] = 1.0
    M[8:11, 3:6] = S @ R
    M[8:11, 8:11] = R
    M[11:14, 3:6] = ((t @ t) * np.eye(3) - 2.0 * np.outer(t, t)) @ R
    M[11:14, 7] = -2.0 * t
    M[11:14, 8:11] = -2.0 * S @ R
    M[11:14, 11:14] = R
    M[14, 14] = 1.0
    return M


def rotation_bases(axes: NDArray) -> NDArray[np.float64]:
    """``(n, 3, 15, 15)``: :func:`_rot_basis` of each unit axis (the rows of ``axes``, (n, 3)), at once."""
    a = np.asarray(axes, float).reshape(-1, 3)
    K = np.zeros((len(a), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -a[:, 2], a[:, 1], -a[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = a[:, 2], -a[:, 1], a[:, 0]
    KK = K @ K
    parts = np.stack([np.eye(3) + KK, K, -KK], axis=1)  # (n, 3, 3, 3)
    out = np.zeros((len(a), 3, 15, 15))
    for s in (slice(0, 3), slice(3, 6), slice(8, 11), slice(11, 14)):
        out[:, :, s, s] = parts
    out[:, 0, 6, 6] = out[:, 0, 7, 7] = out[:, 0, 14, 14] = 1.0
    return out


def _rot_basis(a: NDArray) -> NDArray[np.float64]:
    """``(3, 15, 15)``: ``line_rep(Rot(a, q)) = K[0] + sin q K[1] + cos q K[2]`` (Rodrigues, unit ``a``)."""
    return rotation_bases(a)[0]


def _rot(a: NDArray, q: float) -> NDArray:
    K = _skew(a)
    return np.eye(3) + math.sin(q) * K + (1.0 - math.cos(q)) * (K @ K)


def _shift(phi: float) -> NDArray:
    """``m(phi + t) = S m(t)`` for ``m = (1, sin, cos)``."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])


@dataclass(frozen=True)
class Loop:
    """The closure of one robot: joint placements, unit axes, last-joint-to-TCP frame, world<-base."""

    P: tuple[NDArray, ...]  # 6 x (4, 4)
    axes: tuple[NDArray, ...]  # 6 x (3,)
    F: NDArray  # (4, 4)
    T_world_base: NDArray  # (4, 4)

    def links(self, T: NDArray) -> list[NDArray]:
        """``X_1 .. X_6`` of the loop for the TCP target ``T`` (base frame)."""
        Tw = self.T_world_base @ T
        return [*self.P[1:], self.F @ np.linalg.inv(Tw) @ self.P[0]]

    @cached_property
    def bases(self) -> dict[int, tuple[NDArray, NDArray]]:
        """By loop direction: the rotation bases ``(K, Kinv)`` (6, 3, 15, 15) of the axes in loop order
        (:func:`rotation_bases` of ``a_k`` and of ``-a_k``: the same but for the sign of the sine part)."""
        Kp = rotation_bases(np.array(self.axes))
        Km = Kp.copy()
        Km[:, 1] *= -1.0
        return {1: (Kp, Km), -1: (np.ascontiguousarray(Km[::-1]), np.ascontiguousarray(Kp[::-1]))}

    @cached_property
    def placements(self) -> NDArray[np.float64]:
        """``P`` as one (6, 4, 4) array."""
        return np.ascontiguousarray(np.array(self.P))


@lru_cache(maxsize=None)
def _offsets(direction: int, e: int, seed: int) -> tuple[float, float, tuple[float, ...], NDArray]:
    """A formulation's random offsets ``phi_b, phi_c``, the eigen joint's ``phi_e`` tried in turn, and its
    ``bc_map``: the same for every robot (seeded by the formulation), computed once per process."""
    rng = np.random.default_rng(seed + 17 * (e + 6 * (direction < 0)))
    phi_b, phi_c = rng.uniform(-np.pi, np.pi, 2)
    phi_e = tuple(float(x) for x in rng.uniform(-np.pi, np.pi, 3))
    bc_map = np.kron(_shift(phi_b), _shift(phi_c)) @ _HH  # trig (b, c) products -> monomials x_b^i x_c^j
    bc_map.flags.writeable = False
    return float(phi_b), float(phi_c), phi_e, bc_map


class Formulation:
    """One ``(direction, e)`` elimination for one robot: constant parts computed once.

    ``joints[k]``: the robot joint (0-based) at loop position ``k``; ``pose_at``: the loop
    position of the pose-dependent link.
    """

    def __init__(self, loop: Loop, direction: int, e: int, seed: int = 0) -> None:
        self.loop, self.direction, self.e = loop, direction, e
        if direction == 1:
            self.joints = list(range(6))
            self.axes = [np.asarray(a, float) for a in loop.axes]
        else:
            self.joints = [5 - k for k in range(6)]
            self.axes = [-np.asarray(loop.axes[5 - k], float) for k in range(6)]
        self.pos = [(e + i) % 6 for i in range(6)]  # loop positions e .. e+5
        self.phi_b, self.phi_c, self.phi_e, self.bc_map = _offsets(direction, e, seed)
        self.W = None  # row combination when more than 6 equations survive (set per pose)
        self._K, self._Kinv = loop.bases[direction]  # shared by the loop's formulations of this direction
        self.K, self.Kinv = list(self._K), list(self._Kinv)  # a subclass may replace a position's basis
        self.f_line = np.zeros(15)  # line_vector(0, axis) of the joint at e+3
        self.f_line[3:6] = self.axes[self.pos[3]]
        self.f_line[14] = 1.0
        self._compiled: tuple | None = None

    def compiled_args(self) -> tuple:
        """The constant arguments of :func:`kr16kin.ik.general.kernels.candidates` (built once)."""
        if self._compiled is None:
            form = np.array([self.direction, self.e, self.phi_b, self.phi_c, self.phi_e[0], *self.joints], float)
            self._compiled = (self.loop.placements, np.ascontiguousarray(self.loop.F),
                              np.ascontiguousarray(self.loop.T_world_base), form, self._K, self._Kinv,
                              np.ascontiguousarray(self.bc_map), _BASIS)
        return self._compiled

    def _loop_links(self, T: NDArray) -> list[NDArray]:
        """Loop links in loop order (after each rotation), as 4x4."""
        X = self.loop.links(T)
        if self.direction == 1:
            return X
        # reversed loop: R6^-1 X5^-1 R5^-1 X4^-1 ... R1^-1 X6^-1 ; after loop position k (joint 5-k) comes X_{5-k-1}^-1
        return [np.linalg.inv(X[(4 - k) % 6]) for k in range(6)]

    def matrices(self, T: NDArray) -> tuple[NDArray, NDArray]:
        """``P`` (3, 14, 9): ``f_L = sum_a m_a(q_e) P[a] . m_bc`` and ``Q`` (14, 9): ``f_R = Q . m_54``."""
        X = self._loop_links(T)
        e0, e1, e2, e3, e4, e5 = self.pos
        f = self.f_line
        # left: R_e X_e R_{e+1} X_{e+1} R_{e+2} X_{e+2} . line
        w = line_rep(X[e2]) @ f
        w = np.einsum("cij,j->ci", self.K[e2], w)  # (c, 15)
        w = w @ line_rep(X[e1]).T
        w = np.einsum("bij,cj->bci", self.K[e1], w)  # (b, c, 15)
        w = w @ line_rep(X[e0]).T
        V = np.einsum("aij,bcj->abci", self.K[e0], w)  # (a, b, c, 15)
        # right: X_{e+5}^-1 R_{e+5}^-1 X_{e+4}^-1 R_{e+4}^-1 X_{e+3}^-1 . line
        g = line_rep(np.linalg.inv(X[e3])) @ f
        g = np.einsum("bij,j->bi", self.Kinv[e4], g)
        g = g @ line_rep(np.linalg.inv(X[e4])).T
        U = np.einsum("aij,bj->abi", self.Kinv[e5], g)
        U = U @ line_rep(np.linalg.inv(X[e5])).T  # (a over e+5, b over e+4, 15)
        P = V[..., :14].reshape(len(V), 9, 14).transpose(0, 2, 1)  # len(V): 3 (9 for a coupled eigen joint)
        Q = U[..., :14].reshape(9, 14).T
        return P, Q

    def rotation(self, k: int, q: float) -> NDArray:
        """The rotation at loop position ``k`` by ``q`` (3x3)."""
        return _rot(self.axes[k], q)

    def closure_angle(self, T: NDArray, th: dict[int, float]) -> float:
        """``q`` at loop position e+3 from the others (the loop's rotation about its axis)."""
        X = self._loop_links(T)
        e3 = self.pos[3]
        G = X[e3][:3, :3].copy()
        for i in range(4, 9):
            k = (self.e + i) % 6
            G = G @ self.rotation(k, th[k]) @ X[k][:3, :3]
        M = G.T  # Rot(a, q) = G^-1
        a = self.axes[e3]
        s = 0.5 * (a[0] * (M[2, 1] - M[1, 2]) + a[1] * (M[0, 2] - M[2, 0]) + a[2] * (M[1, 0] - M[0, 1]))
        c = 0.5 * (np.trace(M) - a @ M @ a)
        return math.atan2(s, c)


def _null_left(Q8: NDArray) -> NDArray:
    """Orthonormal rows spanning the left null space of ``Q8`` (14 x 8): at least 6."""
    U, S, _ = np.linalg.svd(Q8)
    r = int(np.sum(S > RANK_TOL * S[0])) if S[0] > 0 else 0
    return U[:, r:].T


def _angle(x: complex) -> complex:
    """``2 atan(x)`` for complex ``x`` (the angle of a half-angle tangent)."""
    return 2.0 * np.arctan(x)

def root_groups(w: NDArray[np.complex128]) -> tuple[NDArray[np.int64], NDArray[np.float64], list[list[int]]]:
    """The real roots among the eigenvalues ``w`` of a pencil in the half-angle tangent of the eigen joint.

    Returns ``(idx, t_e, groups)``: the indices into ``w`` of the finite, real (``IMAG_TOL``) roots sorted
    by their angle, those angles ``t_e`` [rad], and the clusters of (nearly, ``CLUSTER_TOL``) equal roots
    as lists of positions in ``idx`` (a cluster shares an eigenspace). ``x = +-i`` is an angle at infinity:
    dropped, without a numpy warning.
    """
    ok = np.isfinite(w)
    ang = np.full(len(w), np.nan + 0j)
    with np.errstate(divide="ignore", invalid="ignore"):
        ang[ok] = _angle(w[ok])
    idx = np.flatnonzero(ok & (np.abs(ang.imag) < IMAG_TOL))
    t_e = ang.real[idx]
    order = np.argsort(t_e)
    idx, t_e = idx[order], t_e[order]
    groups: list[list[int]] = []
    for i in range(len(idx)):
        if groups and abs(t_e[i] - t_e[groups[-1][-1]]) < CLUSTER_TOL:
            groups[-1].append(i)
        else:
            groups.append([i])
    return idx, t_e, groups



def _read_bc(v: NDArray) -> tuple[float, float]:
    """Angles (offset-free) of the power-product joints from a monomial vector ``v`` (12,) ``x_b^i x_c^j``."""
    V = v.reshape(4, 3)
    V = V / V.flat[np.argmax(np.abs(V))]
    V = V.real
    Wb = V[:3] ** 2 + V[1:] ** 2
    i, j = np.unravel_index(np.argmax(Wb), Wb.shape)
    tb = 2.0 * math.atan2(V[i + 1, j], V[i, j])
    Wc = V[:, :2] ** 2 + V[:, 1:] ** 2
    i, j = np.unravel_index(np.argmax(Wc), Wc.shape)
    tc = 2.0 * math.atan2(V[i, j + 1], V[i, j])
    return tb, tc


def _split_cluster(N: NDArray) -> list[NDArray]:
    """Monomial vectors inside the span of ``N`` (12 x k), separated by the shift structure
    (``x_b`` multiplies row (i, j) into (i+1, j); ``x_c``: (i, j) into (i, j+1))."""
    k = N.shape[1]
    if k == 1:
        return [N[:, 0]]
    Nm = N.reshape(4, 3, k)
    lo_b, hi_b = Nm[:3].reshape(9, k), Nm[1:].reshape(9, k)
    lo_c, hi_c = Nm[:, :2].reshape(8, k), Nm[:, 1:].reshape(8, k)
    Mb = np.linalg.lstsq(lo_b, hi_b, rcond=None)[0]
    Mc = np.linalg.lstsq(lo_c, hi_c, rcond=None)[0]
    _, C = np.linalg.eig(Mb + 0.6180339887 * Mc)
    return [N @ C[:, i] for i in range(k)]


def pencil(P: NDArray, Q: NDArray, F: Formulation, shift: NDArray, H: NDArray) -> tuple[list[NDArray], NDArray, NDArray]:
    """The pencil of ``F`` at the target's ``(P, Q)``: its ``H.shape[1]`` coefficient matrices (12 x 12,
    ascending powers of ``x_e``), ``Q8`` and the trig-form ``Pc``. ``shift`` maps the eigen joint's trig
    monomials at ``q_e`` to those of ``t`` with ``q_e = phi_e + t``; ``H`` maps those to monomials of ``x_e``."""
    Pc = P.copy()
    Pc[0][:, 0] -= Q[:, 0]
    Q8 = Q[:, 1:]
    N = _null_left(Q8)
    E = len(N)
    Pt = np.einsum("ab,aij->bij", shift, Pc)
    C = np.einsum("bk,bij->kij", H, Pt)  # (k, 14, 9)
    C = np.einsum("rs,ksj->krj", N, C) @ F.bc_map  # (k, E, 9)
    M = np.zeros((H.shape[1], 2 * E, 12))
    M[:, :E, :9] = C
    M[:, E:, 3:] = C
    if E > 6:  # more equations than needed: a fixed random combination keeps every root
        if F.W is None or F.W.shape[1] != 2 * E:
            F.W = np.random.default_rng(F.e + 7).standard_normal((12, 2 * E))
        M = np.einsum("rs,ksj->krj", F.W, M)
    return list(M), Q8, Pc


def _pencil(P: NDArray, Q: NDArray, F: Formulation, phi_e: float) -> tuple[list[NDArray], NDArray, NDArray]:
    """The 12 x 12 ``(C, B, A)`` (coefficients of ``x_e^0, x_e^1, x_e^2``), ``Q8`` and the trig-form ``Pc``:
    ``sum_a m_a(q_e) Pc[a]`` with ``q_e = phi_e + t`` in ``(1, sin t, cos t)``, then in monomials of ``x_e``."""
    return pencil(P, Q, F, _shift(phi_e), _H)


def conditioned_pencil(P: NDArray, Q: NDArray, F: Formulation, pencil: Callable[..., tuple[list[NDArray], NDArray, NDArray]],
                       ) -> tuple[float, float, list[NDArray], NDArray, NDArray]:
    """``(rc, phi_e, M, Q8, Pc)``: the pencil ``pencil(P, Q, F, phi_e)`` (coefficients ``M`` in ascending
    powers of ``x_e``, then ``Q8`` and ``Pc``) of the first offset of ``F.phi_e`` whose leading matrix
    ``M[-1]`` has reciprocal condition number ``rc`` above 1e-8, else of the best one (the eigen joint
    reparametrised until the leading matrix is well conditioned; the 6R and the coupled eliminations)."""
    best = None
    for phi_e in F.phi_e:
        M, Q8, Pc = pencil(P, Q, F, phi_e)
        rc = 1.0 / np.linalg.cond(M[-1])
        if best is None or rc > best[0]:
            best = (float(rc), phi_e, M, Q8, Pc)
        if rc > 1e-8:
            break
    assert best is not None
    return best


def candidates(F: Formulation, T: NDArray) -> tuple[NDArray, dict[str, float]]:
    """Candidate joint vectors ``(K, 6)`` (robot joint order, radians) for the TCP target ``T`` by
    formulation ``F``, and diagnostics (``cond_A``, ``q8_rank_gap``)."""
    P, Q = F.matrices(T)
    rc, phi_e, (C0, C1, C2), Q8, Pc = conditioned_pencil(P, Q, F, _pencil)
    n = 12
    if rc > 1e-10:
        Ai = np.linalg.solve(C2, np.hstack([C0, C1]))
        L = np.zeros((2 * n, 2 * n))
        L[:n, n:] = np.eye(n)
        L[n:, :n], L[n:, n:] = -Ai[:, :n], -Ai[:, n:]
        w, Z = np.linalg.eig(L)
    else:
        L0 = np.block([[np.zeros((n, n)), np.eye(n)], [-C0, -C1]])
        L1 = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), C2]])
        w, Z = sla.eig(L0, L1)
    idx, t_e, groups = root_groups(w)
    out = []
    Us = np.linalg.svd(Q8, compute_uv=False)
    for g in groups:
        te = float(np.mean(t_e[g])) + phi_e
        Zg = Z[:, idx[g]]
        top = Zg[:n]
        use = np.where(np.linalg.norm(top, axis=0) >= 1e-3 * np.linalg.norm(Zg, axis=0), 0, 1)
        Vg = np.column_stack([Zg[:n, i] if use[i] == 0 else Zg[n:, i] for i in range(len(g))])
        if len(g) > 1:
            Vg, _ = np.linalg.qr(Vg)
        for v in _split_cluster(Vg):
            tb, tc = _read_bc(v)
            tb, tc = tb + F.phi_b, tc + F.phi_c
            mb = np.array([1.0, math.sin(tb), math.cos(tb)])
            mc = np.array([1.0, math.sin(tc), math.cos(tc)])
            me = np.array([1.0, math.sin(te), math.cos(te)])
            rhs = np.einsum("a,aij->ij", me, Pc) @ np.kron(mb, mc)
            m54 = np.linalg.lstsq(Q8, rhs, rcond=None)[0]
            m54 = np.concatenate([[1.0], m54]).reshape(3, 3)  # (a over e+5, b over e+4)
            t5 = math.atan2(m54[1, 0], m54[2, 0])
            t4 = math.atan2(m54[0, 1], m54[0, 2])
            pos = F.pos
            th = {pos[0]: te, pos[1]: tb, pos[2]: tc, pos[4]: t4, pos[5]: t5}
            th[pos[3]] = F.closure_angle(T, th)
            q = np.empty(6)
            for k in range(6):
                q[F.joints[k]] = th[k]
            out.append(q)
    return np.array(out).reshape(-1, 6), {"rcond_A": float(rc), "q8_gap": float(Us[-1] / Us[0]) if Us[0] > 0 else 0.0}
