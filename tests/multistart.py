"""An independent reference for "every IK solution": multi-start numeric search on Pinocchio's model.

No part of kr16kin's solvers or kernels is used. Stage 1 runs damped Gauss-Newton
(Levenberg-Marquardt) from ``n_starts`` uniform random configurations at once, vectorised
in numpy over the starts, with forward kinematics and Jacobians computed here from the
Pinocchio model's own joint placements and axes. Stage 2 polishes each distinct converged
configuration with ``scipy.optimize.least_squares`` on ``pinocchio.framesForwardKinematics``
(residual: the SE(3) log of the error, Pinocchio's ``log6``) and keeps it when the residual is
under ``tol``. Distinct: more than ``distinct_tol`` rad apart (max over joints, mod 2 pi).

Completeness is statistical: a solution whose basin of attraction covers a fraction ``p`` of
the joint torus is missed with probability ``(1 - p)^n_starts``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from kr16kin import Robot


def _wrap(a: NDArray) -> NDArray:
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


def wrapped_distance(A: NDArray, b: NDArray) -> NDArray:
    """Max over joints of the angle between rows of ``A`` and ``b``, mod 2 pi."""
    d = np.abs(np.asarray(A) - b) % (2 * np.pi)
    return np.minimum(d, 2 * np.pi - d).max(axis=-1)


class _Table:
    """The chain as Pinocchio holds it: placements, axes, tip frame (world frame)."""

    def __init__(self, robot: Robot) -> None:
        m = robot.model
        self.P = np.array([m.jointPlacements[i].homogeneous for i in range(1, 7)])
        axes = []
        for i in range(1, 7):
            j = m.joints[i]
            ax = {"JointModelRX": (1, 0, 0), "JointModelRY": (0, 1, 0), "JointModelRZ": (0, 0, 1)}.get(j.shortname())
            axes.append(np.asarray(ax if ax is not None else j.extract().axis, float))
        self.a = np.array(axes)
        fid = m.getFrameId(robot.tip_link)
        self.F = m.frames[fid].placement.homogeneous @ robot.tool
        bid = m.getFrameId(robot.base_link)
        d = m.createData()
        pin.framesForwardKinematics(m, d, pin.neutral(m))
        self.Twb = d.oMf[bid].homogeneous.copy()

    def fk_jac(self, Q: NDArray) -> tuple[NDArray, NDArray]:
        """World TCP poses (N, 4, 4) and world-frame Jacobians (N, 6, 6) rows [v; w]."""
        N = len(Q)
        T = np.broadcast_to(np.eye(4), (N, 4, 4)).copy()
        org, z = np.empty((N, 6, 3)), np.empty((N, 6, 3))
        for i in range(6):
            T = T @ self.P[i]
            a = self.a[i]
            K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            s, c = np.sin(Q[:, i])[:, None, None], np.cos(Q[:, i])[:, None, None]
            R = np.eye(3) + s * K + (1 - c) * (K @ K)
            org[:, i], z[:, i] = T[:, :3, 3], T[:, :3, :3] @ a
            T[:, :3, :3] = T[:, :3, :3] @ R
        T = T @ self.F
        J = np.empty((N, 6, 6))
        J[:, :3] = np.cross(z, T[:, None, :3, 3] - org).transpose(0, 2, 1)
        J[:, 3:] = z.transpose(0, 2, 1)
        return T, J


def _errors(T: NDArray, Tt: NDArray) -> NDArray:
    e = np.empty((len(T), 6))
    e[:, :3] = Tt[:3, 3] - T[:, :3, 3]
    e[:, 3:] = Rotation.from_matrix(Tt[:3, :3] @ np.swapaxes(T[:, :3, :3], 1, 2)).as_rotvec()
    return e


def multistart(robot: Robot, target: NDArray, n_starts: int = 2000, seed: int = 0, tol: float = 1e-10,
               distinct_tol: float = 1e-6, iterations: int = 60) -> NDArray[np.float64]:
    """Every distinct solution the search finds, ``(K, 6)`` in (-pi, pi] (no joint limits)."""
    tab = _Table(robot)
    Tt = tab.Twb @ target
    rng = np.random.default_rng(seed)
    Q = rng.uniform(-np.pi, np.pi, (n_starts, 6))
    lam = np.full(n_starts, 1e-3)
    T, J = tab.fk_jac(Q)
    e = _errors(T, Tt)
    err = np.linalg.norm(e, axis=1)
    active = np.ones(n_starts, bool)
    for _ in range(iterations):
        idx = np.flatnonzero(active)
        if not len(idx):
            break
        Ji, ei = J[idx], e[idx]
        JT = np.swapaxes(Ji, 1, 2)
        A = JT @ Ji + lam[idx, None, None] * np.eye(6)
        dq = np.linalg.solve(A, (JT @ ei[:, :, None]))[:, :, 0]
        Qn = Q[idx] + dq
        Tn, Jn = tab.fk_jac(Qn)
        en = _errors(Tn, Tt)
        errn = np.linalg.norm(en, axis=1)
        better = errn < err[idx]
        b = idx[better]
        Q[b], J[b], e[b], err[b] = Qn[better], Jn[better], en[better], errn[better]
        lam[idx] = np.where(better, np.maximum(lam[idx] / 3, 1e-12), np.minimum(lam[idx] * 10, 1e6))
        active[idx] = (err[idx] > 1e-12) & (lam[idx] < 1e6)  # converged or stuck: stop
    found: list[NDArray] = []
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId(robot.tip_link)
    Mt = pin.SE3(Tt @ np.linalg.inv(robot.tool))

    def residual(q: NDArray) -> NDArray:
        pin.framesForwardKinematics(model, data, q)
        return pin.log6(data.oMf[fid].actInv(Mt)).vector

    for i in np.argsort(err):
        if err[i] > 1e-6:
            break
        q = _wrap(Q[i])
        if found and wrapped_distance(np.array(found), q).min() < distinct_tol:
            continue
        r = least_squares(residual, q, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
        q = _wrap(r.x)
        if np.linalg.norm(residual(q)) <= tol and not (found and wrapped_distance(np.array(found), q).min()
                                                      < distinct_tol):
            found.append(q)
    return np.array(found).reshape(-1, 6)
