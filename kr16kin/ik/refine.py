"""Newton refinement of IK solutions on the exact model, for any 6R chain.

Closed forms on a snapped copy of a model (:mod:`kr16kin.ik.closed_form.detect`), the
general 6R solver's roots and compensated IK on a calibrated arm all end the same way: a
configuration close to a solution of the exact model, to be polished to rounding level.
:func:`refine` does that for many configurations at once; :func:`newton_row` is the same
step compiled, for the closed-form kernels to call in-line.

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
   corrects what the joints can correct); ``q += dq``.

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
from .chain_kernels import chain_constants, chain_frames
from ..tolerances import TOL

if TYPE_CHECKING:
    from ..chain.model import Arm as Robot

__all__ = ["Refinement", "refine", "newton_row"]

@njit(cache=True, inline="always", error_model="numpy")
def _rotation_error(T, target, e):
    """``e[3:6]`` := ``log(R_target R^T)`` (rotation vector, base frame); returns its angle [rad]."""
    m = np.empty((3, 3))
    for r in range(3):
        for k in range(3):
            m[r, k] = target[r, 0] * T[k, 0] + target[r, 1] * T[k, 1] + target[r, 2] * T[k, 2]
    vx, vy, vz = m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]
    s2 = math.sqrt(vx * vx + vy * vy + vz * vz)  # 2 sin(angle)
    angle = math.atan2(0.5 * s2, 0.5 * (m[0, 0] + m[1, 1] + m[2, 2] - 1.0))
    f = 0.5 if s2 < 1e-12 else angle / s2  # angle / (2 sin angle), -> 1/2 at 0
    e[3], e[4], e[5] = f * vx, f * vy, f * vz
    return angle


@njit(cache=True, error_model="numpy")
def _solve6(A, b, x):
    """``x`` := ``A^-1 b`` by Gaussian elimination with partial pivoting (``A``, ``b`` overwritten);
    False when a pivot is below ``1e-13`` of the largest entry (singular)."""
    scale = 0.0
    for r in range(6):
        for k in range(6):
            scale = max(scale, abs(A[r, k]))
    for k in range(6):
        p = k
        for r in range(k + 1, 6):
            if abs(A[r, k]) > abs(A[p, k]):
                p = r
        if abs(A[p, k]) <= 1e-13 * scale:
            return False
        if p != k:
            for j in range(6):
                A[k, j], A[p, j] = A[p, j], A[k, j]
            b[k], b[p] = b[p], b[k]
        for r in range(k + 1, 6):
            f = A[r, k] / A[k, k]
            for j in range(k, 6):
                A[r, j] -= f * A[k, j]
            b[r] -= f * b[k]
    for k in range(5, -1, -1):
        s = b[k]
        for j in range(k + 1, 6):
            s -= A[k, j] * x[j]
        x[k] = s / A[k, k]
    return True


@njit(cache=True, error_model="numpy")
def newton_row(c, target, q, tol, max_iterations, res):
    """Refine ``q`` (6,) in place towards the TCP pose ``target`` (4x4) on the chain ``c``
    (a vector starting with :data:`kr16kin.ik.chain_kernels.CHAIN`).

    ``res`` (3,) := position residual [m], orientation residual [rad], steps taken. Returns True
    when both residuals are under ``tol``.
    """
    z = np.empty((6, 3))
    o = np.empty((6, 3))
    T = np.empty((4, 4))
    J = np.empty((6, 6))
    e = np.empty(6)
    dq = np.empty(6)
    it = 0
    ok = False
    while True:
        chain_frames(c, q, z, o, T)
        for r in range(3):
            e[r] = target[r, 3] - T[r, 3]
        pos = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        ori = _rotation_error(T, target, e)
        if pos <= tol and ori <= tol:
            ok = True
            break
        if it >= max_iterations or not (pos < 1e3 and ori < 1e3):  # NaN or diverged: give up
            break
        it += 1
        for i in range(6):
            dx, dy, dz = T[0, 3] - o[i, 0], T[1, 3] - o[i, 1], T[2, 3] - o[i, 2]
            J[0, i] = z[i, 1] * dz - z[i, 2] * dy
            J[1, i] = z[i, 2] * dx - z[i, 0] * dz
            J[2, i] = z[i, 0] * dy - z[i, 1] * dx
            J[3, i], J[4, i], J[5, i] = z[i, 0], z[i, 1], z[i, 2]
        Jc = J.copy()
        ec = e.copy()
        if not _solve6(Jc, ec, dq):  # singular: the least-squares step
            dq[:] = np.linalg.lstsq(J, e, rcond=1e-12)[0]
        for i in range(6):
            q[i] += dq[i]
    res[0], res[1], res[2] = pos, ori, it
    return ok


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
    T = np.ascontiguousarray(np.broadcast_to(T, (len(q), 4, 4)) if T.shape == (4, 4) else T)
    if T.shape != (len(q), 4, 4):
        raise InputError(f"target must be (4, 4) or (K, 4, 4) with K = {len(q)}, got {np.shape(target)}")
    if int(max_iterations) < 1:
        raise InputError(f"max_iterations must be >= 1, got {max_iterations}")
    converged = np.empty(len(q), bool)
    res = np.empty((len(q), 3))
    _refine_rows(chain_constants(robot), T, q, float(tol), int(max_iterations), converged, res)
    return Refinement(q, converged, res[:, 0].copy(), res[:, 1].copy(), res[:, 2].astype(int))
