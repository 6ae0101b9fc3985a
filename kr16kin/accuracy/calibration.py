"""Geometric calibration: identify joint-placement errors and joint zero offsets from a campaign.

Given joint readings ``q (N, 6)`` and measured TCP positions ``(N, 3)`` (a laser tracker in
the base frame), :func:`calibrate` finds the geometric parameters of
:mod:`kr16kin.accuracy.kinparams` (origin translations, zero offsets, axis tilts) that make the FK
reproduce the measurements, and returns a calibrated :class:`~kr16kin.Robot` (an ordinary
Robot built from a URDF with the identified origins; zero offsets are folded into the origin
``rpy``, limits keep meaning controller readings).

Steps (the classic identification procedure, e.g. Khalil & Dombre, *Modeling,
Identification and Control of Robots*, ch. 11):

1. Identifiability. The identification Jacobian ``d p / d x`` (``3N x 42`` for a 6R arm) at
   the nominal geometry, each column scaled to unit norm, is rank deficient: position-only
   measurements cannot see, e.g., a rotation of the tip frame, a zero offset of A6 when the
   TCP is on the A6 axis, or a translation along an axis that another parameter already
   moves. Parameters are taken greedily in a fixed preference order (zero offsets, then
   translations, then tilts; chain order within each) and a parameter is kept only if its
   column adds to the span of those kept (relative residual > ``tol``). The others are
   reported as not identifiable (held at their nominal value: their effect, if any, is absorbed
   by the kept ones). The singular values of the kept columns are reported too.
2. Nonlinear least squares (:func:`scipy.optimize.least_squares`, Levenberg-Marquardt,
   analytic Jacobian) on the kept parameters, residual ``measured - FK(q; x)``.
3. The calibrated robot, the parameters with standard errors (``sigma^2 (J^T J)^-1``), and the
   RMS before and after on the training campaign.

Cyclic transmission errors can be identified in the same least squares (``harmonics > 0``:
a joint-space Fourier series per joint, :mod:`kr16kin.accuracy.jointerrors`). What is still left
(compliance, unmodelled harmonics) can be fitted afterwards with the paper's
:class:`kr16kin.accuracy.errormodel.FourierErrorModel` on the calibrated robot.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from .errormodel import ErrorModel, NullErrorModel, Score, check_campaign, error_stats
from ..errors import InputError
from .jointerrors import JointFourierErrorModel
from .kinparams import ParametricChain, perturbed_robot
from ..chain.model import Arm

__all__ = ["calibrate", "identifiable_parameters", "CalibrationResult", "Identifiability", "write_urdf"]

_ORDER = {"zero": 0, "x": 1, "y": 1, "z": 1}


@dataclass(frozen=True)
class Identifiability:
    """Which geometric parameters a set of configurations can identify.

    Attributes:
        names: all parameter names.
        identifiable: names kept, in preference order.
        not_identifiable: names left at nominal.
        rank: numerical rank of the full (column-scaled) identification Jacobian.
        singular_values: of the column-scaled Jacobian of the kept parameters, descending.
    """

    names: tuple[str, ...]
    identifiable: tuple[str, ...]
    not_identifiable: tuple[str, ...]
    rank: int
    singular_values: NDArray[np.float64]

    @property
    def condition(self) -> float:
        s = self.singular_values
        return float(s[0] / s[-1]) if len(s) else float("nan")


def _preference(chain: ParametricChain) -> list[int]:
    tip = chain.tip_joint
    key = [(p.joint == tip, _ORDER.get(p.kind, 2), k) for k, p in enumerate(chain.parameters)]
    return [k for *_, k in sorted(key)]


def identifiable_parameters(chain: ParametricChain, q: ArrayLike, *, tol: float = 1e-6) -> Identifiability:
    """Greedy identifiable subset of the chain's parameters on configurations ``q`` (step 1).

    Raises:
        InputError: bad ``q``.
    """
    J = chain.jacobian(q).reshape(-1, chain.size)
    norms = np.linalg.norm(J, axis=0)
    moves = norms > 1e-12 * max(norms.max(), 1e-300)  # columns that move the TCP at all
    Js = np.where(moves, J / np.where(moves, norms, 1.0), 0.0)
    keep: list[int] = []
    basis = np.zeros((J.shape[0], 0))
    for k in _preference(chain):
        if not moves[k]:
            continue
        v = Js[:, k] - basis @ (basis.T @ Js[:, k])
        v -= basis @ (basis.T @ v)  # re-orthogonalise (Gram-Schmidt twice)
        if np.linalg.norm(v) > tol:
            keep.append(k)
            basis = np.hstack([basis, (v / np.linalg.norm(v))[:, None]])
    sv_all = np.linalg.svd(Js, compute_uv=False)
    rank = int(np.sum(sv_all > sv_all[0] * tol))
    sv = np.linalg.svd(Js[:, keep], compute_uv=False) if keep else np.zeros(0)
    names = tuple(chain.names)
    kept = tuple(names[k] for k in keep)
    return Identifiability(names, kept, tuple(n for n in names if n not in kept), rank, sv)


@dataclass(frozen=True)
class CalibrationResult:
    """What :func:`calibrate` found.

    Attributes:
        robot: the calibrated :class:`Robot` (its ``fk`` predicts the real arm).
        nominal: the robot it started from.
        parameters: every parameter by name (m, rad); not identifiable ones are 0.
        std_errors: standard error of each identified parameter (same units).
        identifiability: see :class:`Identifiability`.
        rms_before, max_before, rms_after, max_after: on the training campaign [m].
        iterations: function evaluations of the least-squares solver; ``message``: its status.
        model: the error model on the calibrated robot: a
            :class:`~kr16kin.accuracy.jointerrors.JointFourierErrorModel` when ``harmonics > 0``, else a
            :class:`~kr16kin.accuracy.errormodel.NullErrorModel`; ``model.predict_positions(q)`` predicts the arm.
    """

    robot: Arm
    nominal: Arm
    parameters: dict[str, float]
    std_errors: dict[str, float]
    identifiability: Identifiability
    rms_before: float
    max_before: float
    rms_after: float
    max_after: float
    iterations: int
    message: str
    model: ErrorModel

    def write_urdf(self, path: str | Path) -> Path:
        """Write the calibrated robot as a URDF file."""
        return write_urdf(self.robot, path)

    def summary(self) -> str:
        """A readable table of the identified parameters (mm, deg) and the fit."""
        lines = [f"identified {len(self.identifiability.identifiable)} of {len(self.parameters)} parameters "
                 f"(rank {self.identifiability.rank}, condition {self.identifiability.condition:.3g}); "
                 f"training RMS {self.rms_before * 1e3:.4f} -> {self.rms_after * 1e3:.4f} mm"]
        for n in self.identifiability.identifiable:
            rot = n.split(".")[-1] not in ("x", "y", "z")
            f, u = (np.degrees(1.0), "deg") if rot else (1e3, "mm")
            lines.append(f"  {n:<24} {self.parameters[n] * f:+10.5f} {u}  +- {self.std_errors[n] * f:.5f}")
        lines.append("  not identifiable (held at nominal): " + ", ".join(self.identifiability.not_identifiable))
        return "\n".join(lines)


def write_urdf(robot: Arm, path: str | Path) -> Path:
    """Write ``robot.urdf_text`` to ``path`` (load it back with :meth:`Robot.from_urdf`)."""
    p = Path(path)
    p.write_text('<?xml version="1.0"?>\n' + robot.urdf_text + "\n")
    return p


def calibrate(robot: Arm, q: ArrayLike, measured: ArrayLike, *, harmonics: int = 0, tol: float = 1e-6,
              fix: tuple[str, ...] = ()) -> CalibrationResult:
    """Identify the arm's geometric parameters from a campaign and return a calibrated robot.

    Args:
        robot: the nominal robot (its ``tool`` is the measured point, e.g. the tracker's reflector).
        q: ``(N, 6)`` joint readings [rad].
        measured: ``(N, 3)`` measured TCP positions [m], base frame.
        harmonics: if > 0, identify cyclic joint-angle errors with ``harmonics`` harmonics per
            joint together with the geometry (a :class:`~kr16kin.accuracy.jointerrors.JointFourierErrorModel`
            without constants, whose constants would duplicate the zero offsets), returned as
            ``joint_model``. Identifying both at once matters: fitted one after the other, the
            geometry absorbs part of the cyclic errors and the rest no longer fits either model.
        tol: identifiability threshold (relative residual of a scaled Jacobian column).
        fix: parameter names to hold at nominal even if identifiable.

    Raises:
        InputError: bad shapes / NaN, an unknown name in ``fix``, or a campaign that cannot
            identify every parameter that position measurements identify on this arm (too few
            or too little varied configurations; the message lists what is missing).
    """
    Q, P = check_campaign(q, measured)
    chain = ParametricChain(robot)
    for n in fix:
        chain.index(n)
    ident = identifiable_parameters(chain, Q, tol=tol)
    # What position measurements can identify on this arm at all (random configurations in the limits):
    generic = identifiable_parameters(chain, np.random.default_rng(0).uniform(robot.lower, robot.upper, (200, 6)),
                                      tol=tol)
    if len(ident.identifiable) < len(generic.identifiable) or 3 * len(Q) <= len(generic.identifiable):
        missing = sorted(set(generic.identifiable) - set(ident.identifiable))
        raise InputError(f"calibrate: {len(Q)} measurements (3 equations each) identify {len(ident.identifiable)} of "
                         f"the {len(generic.identifiable)} identifiable parameters"
                         + (f" (not: {', '.join(missing)})" if missing else "")
                         + f"; measure more than {len(generic.identifiable) // 3} varied configurations "
                         "(several times more is better)")
    keep = [chain.index(n) for n in ident.identifiable if n not in fix]
    jm = JointFourierErrorModel(robot, harmonics, constant=False) if harmonics else None
    D = jm.design3(Q).reshape(3 * len(Q), -1) if jm is not None else np.zeros((3 * len(Q), 0))
    nk = len(keep)
    if 3 * len(Q) <= nk + D.shape[1]:
        raise InputError(f"calibrate: {len(Q)} measurements (3 equations each) for {nk} geometric and "
                         f"{D.shape[1]} joint-error coefficients; measure more configurations or use fewer harmonics")

    def full(xk: NDArray) -> NDArray:
        x = np.zeros(chain.size)
        x[keep] = xk[:nk]
        return x

    def residual(xk: NDArray) -> NDArray:
        return (chain.positions(Q, full(xk)) - P).ravel() + D @ xk[nk:]

    def jac(xk: NDArray) -> NDArray:
        # the joint-error columns are taken at the nominal geometry (second order: ~1e-8 m)
        return np.hstack([chain.jacobian(Q, full(xk))[:, :, keep].reshape(-1, nk), D])

    rb, mb = error_stats(P - robot.fk_position_batch(Q))
    sol = least_squares(residual, np.zeros(nk + D.shape[1]), jac=jac, method="lm",
                        xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200)
    x = full(sol.x)
    calibrated = perturbed_robot(chain, x)
    if jm is not None:
        jm = JointFourierErrorModel(calibrated, harmonics, joints=jm.joints, constant=False)
        jm.coefficients = sol.x[nk:].copy()
        model: ErrorModel = jm
    else:
        model = NullErrorModel(calibrated)
    ra, ma = error_stats(P - model.predict_positions(Q))
    model.train_score = Score(len(Q), rb, mb, ra, ma)
    dof = max(3 * len(Q) - len(sol.x), 1)
    sigma2 = float(np.sum(sol.fun ** 2) / dof)
    Jk = jac(sol.x)
    try:
        se = np.sqrt(np.maximum(np.diag(sigma2 * np.linalg.inv(Jk.T @ Jk)), 0.0))
    except np.linalg.LinAlgError:
        se = np.full(len(sol.x), np.nan)
    std = {chain.names[k]: float(s) for k, s in zip(keep, se)}
    return CalibrationResult(calibrated, robot, dict(zip(chain.names, x.tolist())), std, ident, rb, mb, ra, ma,
                             int(sol.nfev), str(sol.message), model)
