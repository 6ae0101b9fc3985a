"""Newton refinement of IK solutions on the exact model, for any 6R chain.

Closed forms on a snapped copy of a model (:mod:`kr16kin.ik.closed_form.detect`), the
general 6R solver's roots and compensated IK on a calibrated arm all end the same way: a
configuration close to a solution of the exact model, to be polished to rounding level.
:func:`newton` is the one refiner, compiled: :func:`refine` runs it on many configurations at
once, :func:`newton_row` is it on a constants vector for the closed-form kernels, and the
general solver (:mod:`kr16kin.ik.general.kernels`) runs it guarded on its candidates.

Method (Gauss-Newton on SE(3), base frame): with ``F(q)`` the TCP pose by the robot's own
joint chain (the per-joint tables of :meth:`kr16kin.Robot.fk_batch`: placement, axis,
Rodrigues terms),

1. the error ``e = [p_target - p(q); log(R_target R(q)^T)]`` (position [m], rotation vector
   [rad], both in base-frame axes);
2. stop when ``|e_p| <= tol`` and ``|e_R| <= tol`` (converged), or after ``max_iterations``
   (not converged: the caller drops the branch and says so);
3. ``J dq = e`` with the geometric Jacobian ``J`` (columns ``[z_i x (p - o_i); z_i]``, joint
   axes ``z_i`` through origins ``o_i``), solved by Gaussian elimination with partial pivoting,
   or by least squares where ``J`` is singular (a wrist or elbow singularity: the step then
   corrects what the joints can correct); ``q += dq``. Guarded (the general solver's candidates,
   some of them spurious roots far from any solution): the step is halved up to 8 times until
   ``|e_p| + |e_R|`` decreases, the refinement stops when it no longer does, and gives up after 6
   steps still 1e-2 off; where ``J`` is singular the step is damped least squares
   (``(J^T J + 1e-12 I) dq = J^T e``, far cheaper than the SVD of ``lstsq`` on the many spurious
   candidates of special arms).

FK and the Jacobian are the chain kernel's (:func:`kr16kin.chain.kernel.jacobian`).

From a start within ~1e-3 of a solution the error squares at each step (1e-3, 1e-6, 1e-12):
three or four steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..jit import njit
from ..chain import kernel as ck
from .chain_kernels import CHAIN, chain_constants, rotation_gap
from ..tolerances import TOL

if TYPE_CHECKING:
    from ..chain.model import Arm as Robot

__all__ = ["Refinement", "refine", "newton", "newton_row", "pose_error", "solve6", "lu6", "lu6_solve"]

_C = CHAIN.at

@njit(cache=True, error_model="numpy")
def pose_error(T, target, e):  # pragma: no cover - compiled
    """``e`` (6,) := ``[p_target - p, log(R_target R^T)]`` (base frame); returns (``|e_p|`` [m], angle [rad])."""
    for r in range(3):
        e[r] = target[r, 3] - T[r, 3]
    m00, m11, m22, m01, m10, m02, m20, m12, m21 = rotation_gap(T, target)  # R_d R^T
    vx, vy, vz = m21 - m12, m02 - m20, m10 - m01
    s2 = math.sqrt(vx * vx + vy * vy + vz * vz)  # 2 sin(angle)
    ang = math.atan2(0.5 * s2, 0.5 * (m00 + m11 + m22 - 1.0))
    pos = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
    if ang < math.pi - 1e-6:
        f = 0.5 if ang < 1e-8 else ang / s2  # angle / (2 sin angle), -> 1/2 at 0
        e[3], e[4], e[5] = f * vx, f * vy, f * vz
        return pos, ang
    # near pi: the axis from the symmetric part
    ax, ay, az = math.sqrt(max(0.0, (m00 + 1.0) / 2.0)), math.sqrt(max(0.0, (m11 + 1.0) / 2.0)), \
        math.sqrt(max(0.0, (m22 + 1.0) / 2.0))
    if ax >= ay and ax >= az:
        ay, az = math.copysign(ay, m01 + m10), math.copysign(az, m02 + m20)
    elif ay >= az:
        ax, az = math.copysign(ax, m01 + m10), math.copysign(az, m12 + m21)
    else:
        ax, ay = math.copysign(ax, m02 + m20), math.copysign(ay, m12 + m21)
    n = math.sqrt(ax * ax + ay * ay + az * az)
    e[3], e[4], e[5] = ang * ax / n, ang * ay / n, ang * az / n
    return pos, ang


@njit(cache=True, error_model="numpy")
def lu6(M, A):  # pragma: no cover - compiled
    """LU factorisation with partial pivoting of ``M`` (6x6) into the scratch ``A`` (6, 7): ``U`` on and
    above the diagonal, ``L``'s multipliers below, the pivot row of step ``k`` in ``A[k, 6]``. False
    when a pivot falls under 1e-13 of the largest entry (numerically singular)."""
    scale = 0.0
    for r in range(6):
        for c in range(6):
            A[r, c] = M[r, c]
            scale = max(scale, abs(M[r, c]))
    if scale == 0.0:
        return False
    for k in range(6):
        p = k
        for r in range(k + 1, 6):
            if abs(A[r, k]) > abs(A[p, k]):
                p = r
        if abs(A[p, k]) <= 1e-13 * scale:
            return False
        A[k, 6] = p
        if p != k:
            for c in range(6):
                A[k, c], A[p, c] = A[p, c], A[k, c]
        for r in range(k + 1, 6):
            f = A[r, k] / A[k, k]
            A[r, k] = f
            for c in range(k + 1, 6):
                A[r, c] -= f * A[k, c]
    return True


@njit(cache=True, error_model="numpy")
def lu6_solve(A, b, x):  # pragma: no cover - compiled
    """``x`` := ``M^-1 b`` from :func:`lu6`'s factorisation ``A`` of ``M`` (``x`` may be ``b``)."""
    for r in range(6):
        x[r] = b[r]
    for k in range(6):
        p = int(A[k, 6])
        if p != k:
            x[k], x[p] = x[p], x[k]
    for r in range(6):
        for c in range(r):
            x[r] -= A[r, c] * x[c]
    for r in range(5, -1, -1):
        for c in range(r + 1, 6):
            x[r] -= A[r, c] * x[c]
        x[r] /= A[r, r]


@njit(cache=True, error_model="numpy")
def solve6(M, b, x, A):  # pragma: no cover - compiled
    """``x`` := ``M^-1 b`` (6x6) by :func:`lu6` in the scratch ``A`` (6, 7) and :func:`lu6_solve`;
    False (``x`` unset) when a pivot falls under 1e-13 of the largest entry (numerically singular)."""
    if not lu6(M, A):
        return False
    lu6_solve(A, b, x)
    return True


@njit(cache=True, error_model="numpy")
def newton(W, axes, Tb, F, target, q, tol, max_iterations, guarded, T, J, res):  # pragma: no cover - compiled
    """Refine ``q`` (6,) in place towards the TCP pose ``target`` (4x4) on the chain ``W, axes, Tb, F``
    (:mod:`kr16kin.chain.kernel`): the one Newton refiner (module docstring).

    ``guarded`` (the general solver's candidates, which may be spurious roots far from any
    solution): each step is halved up to 8 times until the error ``|e_p| + |e_R|`` decreases, the
    refinement stops when it no longer does, or after 6 steps still 1e-2 off. Unguarded (starts
    near a solution): plain steps.

    On return ``T`` (4x4) and ``J`` (6x6) hold the pose and Jacobian at ``q``; ``res`` (3,) :=
    position residual [m], orientation residual [rad], steps taken. Returns True when both
    residuals are under ``tol``.
    """
    e = np.empty(6)
    dq = np.empty(6)
    qt = np.empty(6)
    A = np.empty((6, 7))
    N = np.empty((6, 6))
    g = np.empty(6)
    ck.jacobian(W, axes, Tb, F, q, T, J)
    pos, ori = pose_error(T, target, e)
    it = 0
    ok = False
    while True:
        if pos <= tol and ori <= tol:
            ok = True
            break
        if it >= max_iterations or not (pos < 1e3 and ori < 1e3):  # NaN or diverged: give up
            break
        if guarded and it >= 6 and pos + ori > 1e-2:  # a spurious candidate: give up early
            break
        it += 1
        if not solve6(J, e, dq, A):  # singular (a wrist or elbow singularity): the least-squares step
            if guarded:
                for r in range(6):
                    g[r] = 0.0
                    for k in range(6):
                        acc = 0.0
                        for m in range(6):
                            acc += J[m, r] * J[m, k]
                        N[r, k] = acc + (1e-12 if r == k else 0.0)
                        g[r] += J[k, r] * e[k]
                if not solve6(N, g, dq, A):
                    break
            else:
                dq[:] = np.linalg.lstsq(J, e, rcond=1e-12)[0]
        if not guarded:
            for i in range(6):
                q[i] += dq[i]
            ck.jacobian(W, axes, Tb, F, q, T, J)
            pos, ori = pose_error(T, target, e)
            continue
        err = pos + ori
        step = 1.0
        improved = False
        for _h in range(9):
            for i in range(6):
                qt[i] = q[i] + step * dq[i]
            ck.jacobian(W, axes, Tb, F, qt, T, J)
            pos, ori = pose_error(T, target, e)
            if pos + ori < err:
                improved = True
                break
            step *= 0.5
        if not improved:
            ck.jacobian(W, axes, Tb, F, q, T, J)
            pos, ori = pose_error(T, target, e)
            break
        for i in range(6):
            q[i] = qt[i]
    res[0], res[1], res[2] = pos, ori, it
    return ok


@njit(cache=True, error_model="numpy")
def newton_row(c, target, q, tol, max_iterations, res):  # pragma: no cover - compiled
    """:func:`newton` (unguarded) on the chain ``c`` (a vector starting with
    :data:`kr16kin.ik.chain_kernels.CHAIN`), for the closed-form kernels."""
    W = c[_C.W].reshape(6, 3, 10)
    axes = c[_C.axes].reshape(6, 3)
    Tb = c[_C.Tb].reshape(4, 4)
    F = c[_C.F].reshape(4, 4)
    return newton(W, axes, Tb, F, target, q, tol, max_iterations, False, np.empty((4, 4)), np.empty((6, 6)), res)


@njit(cache=True, error_model="numpy")
def _refine_rows(c, targets, Q, tol, max_iterations, converged, res):
    for k in range(Q.shape[0]):
        converged[k] = newton_row(c, targets[k], Q[k], tol, max_iterations, res[k])


@dataclass(frozen=True)
class Refinement:
    """What :func:`refine` returns, per configuration.

    Attributes:
        solutions: ``(K, 6)`` refined configurations [rad] (not wrapped: each stays on its winding).
        converged: ``(K,)`` both residuals under the tolerance.
        position_residuals: ``(K,)`` [m] after the last step.
        orientation_residuals: ``(K,)`` [rad] after the last step.
        iterations: ``(K,)`` Newton steps taken.
    """

    solutions: NDArray[np.float64]
    converged: NDArray[np.bool_]
    position_residuals: NDArray[np.float64]
    orientation_residuals: NDArray[np.float64]
    iterations: NDArray[np.int_]

    def reasons(self) -> list[str]:
        """Why each configuration that did not converge was given up ("" where it converged)."""
        return ["" if ok else f"Newton refinement did not converge: residual {p:.3g} m / {o:.3g} rad after {int(n)} steps"
                for ok, p, o, n in zip(self.converged, self.position_residuals, self.orientation_residuals,
                                       self.iterations)]


def refine(robot: Robot, target: ArrayLike, Q: ArrayLike, *, tol: float = TOL.refine,
           max_iterations: int = TOL.refine_iterations) -> Refinement:
    """Newton-refine configurations ``Q`` onto TCP pose(s) ``target`` on ``robot``'s exact chain.

    Args:
        robot: the model whose FK is to be met (its tool frame included).
        target: one validated 4x4 TCP pose, or one per configuration ``(K, 4, 4)``.
        Q: ``(K, 6)`` (or ``(6,)``) starting configurations [rad], e.g. a closed form's branches.
        tol: both residuals [m, rad] under which a configuration has converged.
        max_iterations: Newton steps per configuration at most.

    Returns:
        The :class:`Refinement`; ``converged`` says which to keep.

    Raises:
        InputError: shapes that do not match, NaN in ``Q``, or a non-positive ``max_iterations``.
    """
    q = np.array(Q, dtype=float, ndmin=2, order="C")
    if q.ndim != 2 or q.shape[1] != 6:
        raise InputError(f"Q must have shape (K, 6), got {np.shape(Q)}")
    if not np.isfinite(q).all():
        raise InputError("Q holds NaN or inf")
    T = np.asarray(target, dtype=float)
    # a writeable C copy always: a read-only view (broadcast_to of one pose) is another numba signature
    T = np.array(np.broadcast_to(T, (len(q), 4, 4)) if T.shape == (4, 4) else T, order="C")
    if T.shape != (len(q), 4, 4):
        raise InputError(f"target must be (4, 4) or (K, 4, 4) with K = {len(q)}, got {np.shape(target)}")
    if int(max_iterations) < 1:
        raise InputError(f"max_iterations must be >= 1, got {max_iterations}")
    converged = np.empty(len(q), bool)
    res = np.empty((len(q), 3))
    _refine_rows(chain_constants(robot), T, q, float(tol), int(max_iterations), converged, res)
    return Refinement(q, converged, res[:, 0].copy(), res[:, 1].copy(), res[:, 2].astype(int))
