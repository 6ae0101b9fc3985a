"""Every solution of a 6-DOF chain with one mimic coupling: the elimination with a coupled eigen joint.

Some arms drive more than 6 joints with 6 motors: the ABB IRB 5400's wrist (ROS-Industrial's
``abb_irb5400_support``) has ``joint_5b = -joint_5`` between ``joint_5`` and ``joint_6``, on an axis
70 deg from ``joint_5``'s. The pair is one degree of freedom but not one revolute joint (the two
rotations are about different axes), so the 6R elimination of :mod:`kr16kin.ik.general.elimination`
does not apply as it stands. It does with one change, made here.

The coupled *position* (leader row, the fixed placement between, follower row) turns by
``R(q) = Rot(a, q) X Rot(b, m q + o)``, and for ``m = +-1`` its line representation
(:func:`~kr16kin.ik.general.elimination.line_rep`) is linear in the 9 products
``m(q) (x) m(q)``, ``m = (1, sin q, cos q)``, where a revolute joint's is linear in ``m(q)``.
Put at the eigen position of a formulation (the only one where a higher degree does not add
unknowns), it leaves the elimination as it was (the 14 line equations, the left null space of
the eliminated joints' matrix, the 12 monomials of the two power-product joints) and raises the
degree in the eigen joint's half-angle tangent from 2 to 4: a 12 x 12 quartic matrix polynomial,
solved as a 48 x 48 (generalised) eigenproblem. Two formulations have the coupled position as the
eigen joint (one per loop direction); both run and are merged.

Every candidate is refined by Newton steps on the exact model (Pinocchio's FK and Jacobian, which
honour the mimic) and kept only when it converges to 1e-9 m and 1e-9 rad (candidates farther than
:data:`SPURIOUS` from the target are spurious roots of the pencil, dropped unrefined); duplicates
(1e-7 rad, mod 2 pi) are merged. Completeness rests on the elimination (every real root of the quartic
pencil is a candidate), checked in tests/test_mimic_ik.py against a multi-start search.

Supported: one coupled independent joint with one follower next to it on the chain (no other
joint between), multiplier +-1, any offset. Anything else is refused with
:class:`~kr16kin.errors.KinematicsError` at construction (``solver="numeric"`` or ``"bees"`` take
any mimic chain), and so is a geometry on which both formulations degenerate (the solver's
construction-time self-test, :func:`kr16kin.ik.general.selftest.coupled_self_test`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
import scipy.linalg as sla
from numpy.typing import NDArray

from ...errors import KinematicsError
from ...tolerances import TOL
from ..result import wrap_angle
from .elimination import (_H, Formulation, Loop, _read_bc, _rot, _rot_basis, _shift, _split_cluster,
                          conditioned_pencil, line_rep, pencil, root_groups)

if TYPE_CHECKING:
    from ...chain.model import Arm as Robot

__all__ = ["CoupledChain", "CoupledFormulation", "coupled_candidates"]

#: ``(m (x) m)(q) (1 + x^2)^2 = H2^T (1, x, .., x^4)``: row ``3 i + j`` holds the monomial
#: coefficients of ``m_i m_j``.
_H2 = np.array([np.convolve(_H[i], _H[j]) for i in range(3) for j in range(3)])
POSITION_TOL, ORIENTATION_TOL, DUPLICATE_TOL = TOL.position, TOL.orientation, TOL.duplicate
NEWTON_STEPS = 30
#: Candidates farther than this from the target (m or rad) are spurious roots of the pencil, not
#: refined: over 636 candidates of 30 random IRB 5400 poses none lay between 1e-8 and 1e-3.
SPURIOUS = 1e-2
#: A solution whose Jacobian's smallest singular value is under this may have a twin nearby (two
#: real roots close together, which the eigenproblem returns as one, or as a complex pair):
#: Newton runs from it moved by each of ``NEIGHBOUR_STEPS`` [rad] both ways along the near-null
#: direction. On 200 poses each of the KR 16-2, UR5 and TX40 variants with a mimic joint
#: (tests/variants.py) this found the 10 solutions the eigenproblem missed (all on one
#: near-singular pose, smallest singular value 1e-4).
NEAR_SINGULAR = 1e-2
NEIGHBOUR_STEPS = np.array([1e-3, 3e-3, 1e-2, 3e-2, 1e-1])


class CoupledChain:
    """The chain of a robot with one mimic coupling, as 6 loop positions (see the module docstring).

    Attributes:
        loop: the :class:`Loop` of the 6 positions (each position's first row: placement, axis).
        position: the coupled position (0..5, the leader's index in ``q``).
        X_mid: ``(4, 4)`` the follower's placement in the leader's frame.
        b, m, o: the follower's unit axis, multiplier (+-1) and offset [rad].

    Raises:
        KinematicsError: the coupling is not of the supported kind (the message says which).
    """

    def __init__(self, robot: Robot) -> None:
        t = robot.joint_table
        n = len(t)
        src = [int(s) for s in t.source]
        rows: list[list[int]] = [[] for _ in range(6)]
        for r, s in enumerate(src):
            rows[s].append(r)
        coupled = [k for k in range(6) if len(rows[k]) > 1]
        why = ""
        if len(coupled) != 1 or len(rows[coupled[0]]) != 2:
            why = "one independent joint driving exactly one mimic joint"
        elif rows[coupled[0]][1] != rows[coupled[0]][0] + 1:
            why = "the mimic joint right after its leader on the chain (no other joint between)"
        elif abs(abs(float(t.scaling[rows[coupled[0]][1]])) - 1.0) > 1e-12:
            why = "a mimic multiplier of +1 or -1"
        if why or n != 7:
            names = ", ".join(f"{t.names[r]} = {t.scaling[r]:g} * {t.names[t.independent[src[r]]]} + {t.offset[r]:g}"
                              for r in range(n) if r not in t.independent)
            raise KinematicsError(f"{robot.name}: the general solver takes mimic chains with {why or 'one mimic joint'}; "
                                  f'this chain has {names}. Use solver="numeric" or solver="bees" instead.')
        c = coupled[0]
        lead, fol = rows[c]
        first = [rows[k][0] for k in range(6)]
        self.position = c
        self.X_mid = t.placements[fol].copy()
        self.b = np.asarray(t.axes[fol], float)
        self.m, self.o = float(np.sign(t.scaling[fol])), float(t.offset[fol])
        self.loop = Loop(tuple(t.placements[r].copy() for r in first), tuple(t.axes[r].copy() for r in first),
                         robot.T_last_joint_tip @ robot.tool, robot.T_world_base.copy())

    def rotation(self, direction: int, q: float) -> NDArray:
        """The coupled position's rotation in loop order (``direction=-1``: the inverse, reversed)."""
        a = self.loop.axes[self.position]
        Rm = self.X_mid[:3, :3]
        if direction == 1:
            return _rot(a, q) @ Rm @ _rot(self.b, self.m * q + self.o)
        return _rot(-self.b, self.m * q + self.o) @ Rm.T @ _rot(-a, q)

    def basis(self, direction: int) -> NDArray[np.float64]:
        """``(9, 15, 15)``: the line representation of :meth:`rotation` is ``sum m_i(q) m_j(q) B[3 i + j]``."""
        a = np.asarray(self.loop.axes[self.position], float)
        if direction == 1:  # Rot(a, q) X Rot(b, o) Rot(m b, q)
            first, last = _rot_basis(a), _rot_basis(self.m * self.b)
            mid = line_rep(self.X_mid) @ line_rep(_hom(_rot(self.b, self.o)))
        else:  # Rot(-b, o) Rot(-m b, q) X^-1 Rot(-a, q)
            first = np.einsum("ij,kjl->kil", line_rep(_hom(_rot(-self.b, self.o))), _rot_basis(-self.m * self.b))
            mid, last = line_rep(np.linalg.inv(self.X_mid)), _rot_basis(-a)
        return np.array([first[i] @ mid @ last[j] for i in range(3) for j in range(3)])


def _hom(R: NDArray) -> NDArray:
    T = np.eye(4)
    T[:3, :3] = R
    return T


class CoupledFormulation(Formulation):
    """A :class:`Formulation` whose eigen position is the coupled one (``e`` is set by ``direction``)."""

    def __init__(self, chain: CoupledChain, direction: int, seed: int = 0) -> None:
        e = chain.position if direction == 1 else 5 - chain.position
        super().__init__(chain.loop, direction, e, seed)
        self.chain = chain
        self.K[e] = chain.basis(direction)

    def rotation(self, k: int, q: float) -> NDArray:
        if k == self.e:
            return self.chain.rotation(self.direction, q)
        return super().rotation(k, q)


def _pencil(P: NDArray, Q: NDArray, F: CoupledFormulation, phi_e: float) -> tuple[list[NDArray], NDArray, NDArray]:
    """The five 12 x 12 coefficients of ``x_e^0 .. x_e^4``, ``Q8`` and the trig-form ``Pc`` (9, 14, 9)."""
    Se = _shift(phi_e)
    return pencil(P, Q, F, np.kron(Se, Se), _H2)


def coupled_candidates(F: CoupledFormulation, T: NDArray) -> NDArray[np.float64]:
    """Candidate configurations ``(K, 6)`` (radians, ``q`` order) for the TCP target ``T`` by ``F``."""
    P, Q = F.matrices(T)
    rc, phi_e, M, Q8, Pc = conditioned_pencil(P, Q, F, _pencil)
    n, deg = 12, 4
    L0 = np.zeros((deg * n, deg * n))
    for k in range(deg - 1):
        L0[k * n:(k + 1) * n, (k + 1) * n:(k + 2) * n] = np.eye(n)
    if rc > 1e-10:
        A = np.linalg.solve(M[4], np.hstack(M[:4]))
        L0[(deg - 1) * n:, :] = -A
        w, Z = np.linalg.eig(L0)
    else:
        L0[(deg - 1) * n:, :] = -np.hstack(M[:4])
        L1 = np.eye(deg * n)
        L1[(deg - 1) * n:, (deg - 1) * n:] = M[4]
        w, Z = sla.eig(L0, L1)
    idx, t_e, groups = root_groups(w)
    out = []
    for g in groups:
        te = float(np.mean(t_e[g])) + phi_e
        cols = []
        for i in idx[g]:
            blocks = Z[:, i].reshape(deg, n)
            cols.append(blocks[int(np.argmax(np.linalg.norm(blocks, axis=1)))])
        Vg = np.column_stack(cols)
        if len(g) > 1:
            Vg, _ = np.linalg.qr(Vg)
        me = np.array([1.0, math.sin(te), math.cos(te)])
        Pe = np.einsum("a,aij->ij", np.kron(me, me), Pc)
        for v in _split_cluster(Vg):
            tb, tc = _read_bc(v)
            tb, tc = tb + F.phi_b, tc + F.phi_c
            mb = np.array([1.0, math.sin(tb), math.cos(tb)])
            mc = np.array([1.0, math.sin(tc), math.cos(tc)])
            m54 = np.linalg.lstsq(Q8, Pe @ np.kron(mb, mc), rcond=None)[0]
            m54 = np.concatenate([[1.0], m54]).reshape(3, 3)
            pos = F.pos
            th = {pos[0]: te, pos[1]: tb, pos[2]: tc, pos[4]: math.atan2(m54[0, 1], m54[0, 2]),
                  pos[5]: math.atan2(m54[1, 0], m54[2, 0])}
            th[pos[3]] = F.closure_angle(T, th)
            q = np.empty(6)
            for k in range(6):
                q[F.joints[k]] = th[k]
            out.append(q)
    return np.array(out).reshape(-1, 6)


def _residuals(robot: Robot, T: NDArray, Q: NDArray) -> NDArray[np.float64]:
    """``(K, 2)`` position [m] and orientation [rad] residuals of ``Q`` against ``T`` (batched FK)."""
    F = robot.fk_batch(Q)
    dR = np.einsum("ij,kjl->kil", T[:3, :3], np.swapaxes(F[:, :3, :3], 1, 2))
    c = np.clip((np.trace(dR, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    w = np.stack([dR[:, 2, 1] - dR[:, 1, 2], dR[:, 0, 2] - dR[:, 2, 0], dR[:, 1, 0] - dR[:, 0, 1]], axis=1)
    ang = np.arctan2(0.5 * np.linalg.norm(w, axis=1), c)
    return np.column_stack([np.linalg.norm(F[:, :3, 3] - T[:3, 3], axis=1), ang])


def refine(robot: Robot, T: NDArray, Q: NDArray, spurious: float = SPURIOUS) -> tuple[NDArray, NDArray]:
    """Newton steps on the exact model (Pinocchio's FK and Jacobian) from each row of ``Q`` that is
    not already within ``TOL.refine`` of ``T`` nor farther than ``spurious`` (m or rad): the rows
    and their residuals ``(K, 2)`` [m, rad]."""
    Q = Q.copy()
    res = _residuals(robot, T, Q) if len(Q) else np.zeros((0, 2))
    data = robot.model.createData()
    for k in np.flatnonzero((res.max(axis=1) > TOL.refine) & (res.max(axis=1) < spurious)):
        q = Q[k].copy()
        for _ in range(NEWTON_STEPS):
            pin.framesForwardKinematics(robot.model, data, q)
            M = robot.T_base_world @ data.oMf[robot.tip_frame_id].homogeneous @ robot.tool
            e = np.concatenate([T[:3, 3] - M[:3, 3], pin.log3(T[:3, :3] @ M[:3, :3].T)])
            if np.abs(e).max() <= TOL.refine:
                break
            dq = np.linalg.lstsq(robot.jacobian(q), e, rcond=None)[0]
            if not np.all(np.isfinite(dq)):
                break
            q = q + dq
        Q[k] = q
        res[k] = _residuals(robot, T, q[None])[0]
    return Q, res


def _converged(Q: NDArray, res: NDArray) -> tuple[NDArray, NDArray]:
    ok = (res[:, 0] <= POSITION_TOL) & (res[:, 1] <= ORIENTATION_TOL)
    return wrap_angle(Q[ok]), res[ok]


def _distinct(Q: NDArray, res: NDArray) -> list[int]:
    """Rows more than ``DUPLICATE_TOL`` apart (mod 2 pi), the most accurate of each group."""
    keep: list[int] = []
    for i in np.argsort(res.sum(1), kind="stable"):
        d = np.abs(Q[keep] - Q[i]) % (2 * np.pi)
        if not keep or np.minimum(d, 2 * np.pi - d).max(axis=1).min() >= DUPLICATE_TOL:
            keep.append(int(i))
    return keep


def solutions(robot: Robot, forms: list[CoupledFormulation], T: NDArray) -> tuple[NDArray, NDArray, NDArray, dict]:
    """Distinct converged solutions of every formulation of ``forms`` merged, sorted by their angles
    ``(K, 6)`` in (-pi, pi], residuals ``(K, 2)``, smallest singular values ``(K,)`` and facts."""
    info: dict = {"candidates": 0, "formulations": []}
    Cs = []
    for F in forms:
        try:
            C = coupled_candidates(F, T)
        except np.linalg.LinAlgError:
            C = np.zeros((0, 6))
        info["formulations"].append((F.direction, F.e))
        info["candidates"] += len(C)
        Cs.append(C)
    Q, res = _converged(*refine(robot, T, np.concatenate(Cs)))
    J = np.array([robot.jacobian(q) for q in Q]).reshape(-1, 6, 6)
    _, S, Vt = np.linalg.svd(J)
    near = np.flatnonzero(S[:, -1] < NEAR_SINGULAR)
    if len(near):  # a near-double root: its twin lies along the Jacobian's near-null direction
        steps = np.concatenate([NEIGHBOUR_STEPS, -NEIGHBOUR_STEPS])
        starts = (Q[near, None, :] + steps[None, :, None] * Vt[near, None, -1, :]).reshape(-1, 6)
        Q2, res2 = _converged(*refine(robot, T, starts, spurious=np.inf))
        info["neighbour_starts"] = len(starts)
        Q, res = np.concatenate([Q, Q2]), np.concatenate([res, res2])
        J = np.concatenate([J, np.array([robot.jacobian(q) for q in Q2]).reshape(-1, 6, 6)])
        S = np.concatenate([S, np.linalg.svd(J[len(S):], compute_uv=False).reshape(-1, 6)])
    keep = _distinct(Q, res)
    Q, res, smin = Q[keep], res[keep], S[keep, -1]
    order = np.lexsort(Q.T[::-1])
    return Q[order], res[order], smin[order], info

