"""Cyclic joint-angle errors mapped through the Jacobian: a physical alternative to Eq. 25.

The paper's Fourier model (:class:`kr16kin.accuracy.errormodel.FourierErrorModel`) adds a function of
each joint angle to each Cartesian direction. A transmission error, however, is an error of
the *joint angle*, ``dtheta_i(theta_i)``, and moves the TCP by the Jacobian column of that
joint, which depends on the whole posture. :class:`JointFourierErrorModel` models exactly that::

    e(theta) = sum_{i=1..6} J_i(theta) * [c_i + sum_{h=1..r} a_ih cos(h theta_i) + b_ih sin(h theta_i)]

``J_i`` being the positional Jacobian column of joint ``i`` of the reference robot (the
calibrated one, typically). The ``6 (1 + 2 r)`` scalar coefficients (rad) are shared by the
three directions and are linear in the error, so fitting is again linear least squares (with
the same scaling, ridge option and refusals as the paper's models). The constants ``c_i`` are
zero offsets: on a calibrated robot they come out ~0. A joint whose Jacobian column vanishes on
the campaign (A6 with the TCP on its axis) has unidentifiable coefficients: the fit then refuses
without ridge, so use ``joints=`` to leave such joints out.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errormodel import REQUIRED, ErrorModel, check_campaign, fit_least_squares, register
from ..errors import InputError
from .kinparams import ParametricChain
from ..joints import check_q
from ..chain.model import Arm

__all__ = ["JointFourierErrorModel"]


@register
class JointFourierErrorModel(ErrorModel):
    """Joint-space Fourier series of the joint-angle errors, through the Jacobian (module docstring).

    Args:
        robot: the reference robot.
        harmonics: r.
        joints: 1-based joints modelled (default: those whose Jacobian column reaches 1e-3 of
            the largest one over random configurations, i.e. 1..5 for the KR 16-2 measured at
            ``tool0``, which lies on the A6 axis).
        constant: model a constant joint error ``c_i`` too (leave out when the zero offsets
            are identified alongside, as :func:`kr16kin.accuracy.calibration.calibrate` does).
        ridge: ridge penalty on the scaled coefficients.

    Raises:
        InputError: bad ``harmonics`` or ``joints``.
    """

    kind = "joint_fourier"
    saved = {"harmonics": REQUIRED, "joints": REQUIRED, "constant": True}

    def __init__(self, robot: Arm, harmonics: int = 3, *, joints: Sequence[int] | None = None,
                 constant: bool = True, ridge: float = 0.0) -> None:
        if not (isinstance(harmonics, (int, np.integer)) and harmonics >= 0):
            raise InputError(f"harmonics must be an integer >= 0, got {harmonics!r}")
        super().__init__(robot, ridge=ridge)
        self.harmonics = int(harmonics)
        self.constant = bool(constant)
        self._chain = ParametricChain(robot)
        self._zero = [self._chain.index(f"{j.name}.zero") for j in robot.chain]
        if joints is None:
            q = np.random.default_rng(0).uniform(robot.lower, robot.upper, (50, robot.dof))
            J = self._chain.jacobian(q)[:, :, self._zero]
            lever = np.abs(J).max(axis=(0, 1))
            joints = [i + 1 for i in range(robot.dof) if lever[i] > 1e-3 * lever.max()]
        joints = [int(j) for j in joints]
        if not joints or any(j < 1 or j > robot.dof for j in joints) or len(set(joints)) != len(joints):
            raise InputError(f"joints must be distinct integers in 1..{robot.dof}, got {joints}")
        self.joints = joints

    def _basis(self, Q: NDArray) -> NDArray:
        """``(N, J, [1 +] 2r)``: [1,] cos(h q), sin(h q) per modelled joint."""
        qj = Q[:, [j - 1 for j in self.joints]]
        h = np.arange(1, self.harmonics + 1)
        hq = qj[:, :, None] * h
        parts = ([np.ones(qj.shape + (1,))] if self.constant else []) + [np.cos(hq), np.sin(hq)]
        return np.concatenate(parts, axis=2)

    def design3(self, Q: NDArray) -> NDArray:
        """``(N, 3, n_terms)``: TCP displacement [m] per unit coefficient at readings ``Q`` ``(N, 6)``
        (what calibration stacks beside the geometric parameters' Jacobian)."""
        J = self._chain.jacobian(Q)[:, :, [self._zero[j - 1] for j in self.joints]]  # (N, 3, J)
        B = self._basis(Q)  # (N, J, T)
        return (J[:, :, :, None] * B[:, None, :, :]).reshape(len(Q), 3, -1)

    def term_names(self) -> list[str]:
        out = []
        for j in self.joints:
            if self.constant:
                out.append(f"c_{j}")
            out += [f"a_{j},{h} cos({h} th{j})" for h in range(1, self.harmonics + 1)]
            out += [f"b_{j},{h} sin({h} th{j})" for h in range(1, self.harmonics + 1)]
        return out

    def design(self, q: ArrayLike) -> NDArray[np.float64]:
        raise NotImplementedError("JointFourierErrorModel has a (N, 3, n_terms) design: see design3")

    def joint_errors(self, q: ArrayLike) -> NDArray[np.float64]:
        """The modelled joint-angle errors ``(N, 6)`` [rad] (zero for joints not modelled).

        Raises:
            InputError: bad ``q`` or not fitted.
        """
        if self.coefficients is None:
            raise InputError("JointFourierErrorModel is not fitted: call fit(q, measured) first")
        Q = np.atleast_2d(check_q(q, 6))
        c = self.coefficients.reshape(len(self.joints), -1)
        out = np.zeros_like(Q)
        out[:, [j - 1 for j in self.joints]] = np.einsum("njt,jt->nj", self._basis(Q), c)
        return out

    def fit(self, q: ArrayLike, measured: ArrayLike) -> JointFourierErrorModel:
        """Fit the joint-angle error coefficients to a campaign (see :meth:`ErrorModel.fit`).

        Raises:
            InputError: bad shapes / NaN, fewer scalar measurements (3N) than coefficients, or
                a rank-deficient design, without ``ridge``.
        """
        Q, P = check_campaign(q, measured)
        E = (P - self.robot.fk_position_batch(Q)).ravel()
        A = self.design3(Q).reshape(3 * len(Q), -1)
        c, self.underdetermined = fit_least_squares(A, E, self.ridge, len(Q), self.term_names(), "JointFourierErrorModel",
                                         "scalar measurements", constant_first=False)
        self.coefficients = c
        self.train_score = self.score(Q, P)
        return self

    def predict(self, q: ArrayLike) -> NDArray[np.float64]:
        if self.coefficients is None:
            raise InputError("JointFourierErrorModel is not fitted: call fit(q, measured) first")
        return self.design3(np.atleast_2d(check_q(q, 6))) @ self.coefficients

    def _params(self) -> dict[str, Any]:
        return {"harmonics": self.harmonics, "joints": self.joints, "constant": self.constant}

    def _coefficients_json(self) -> dict[str, list[float]]:
        return {"joint": self.coefficients.tolist()}

    def _load_coefficients(self, d: dict[str, Any]) -> NDArray[np.float64]:
        return np.asarray(d["joint"], dtype=float).reshape(-1)
