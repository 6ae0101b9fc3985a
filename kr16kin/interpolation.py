"""Joint interpolation through accuracy points, and time scaling to the velocity limits.

The paper (Section 7) interpolates the joint angles found at the 21 accuracy points with a
6th-order polynomial per joint and feeds those functions to ADAMS as motor inputs. Three
methods are offered, per joint, over a normalised time ``u = t / duration`` in [0, 1] with
the knots at ``u_k`` (by default the accuracy points' arc-length parameters ``s_k``):

* ``"poly6"``: one polynomial of degree ``min(6, P - 1)`` over the whole path, least-squares
  fitted. With more than 7 points it cannot pass through them all; its largest miss at the
  knots is reported as ``fit_residual`` (per joint, rad): what the paper's choice costs.
* ``"cubic"``: a C2 cubic spline through the points, clamped (zero velocity at both ends).
* ``"quintic"``: a C4 quintic spline through the points, zero velocity and acceleration at
  both ends (scipy ``make_interp_spline``, ``k=5``).

Time scaling: with ``q(t) = f(t / T)``, ``qd = f'(u) / T``; the shortest duration ``T`` for
which no joint exceeds ``robot.velocity_limits`` is ``max_j max_u |f_j'(u)| / v_j`` (measured
on a dense grid, times ``margin`` >= 1). A longer requested duration is kept.
:meth:`JointTrajectory.sample` gives a :class:`SampledTrajectory` with ``t``, ``q``, ``qd``,
``qdd`` (what the viewer, verification and dynamics consume). SI units, radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline, make_interp_spline

from .errors import InputError

__all__ = ["Method", "METHODS", "JointTrajectory", "SampledTrajectory", "interpolate"]

Method = Literal["poly6", "cubic", "quintic"]
METHODS: tuple[str, ...] = ("poly6", "cubic", "quintic")

#: Grid on which the peak joint speed is measured for the time scaling.
_SPEED_GRID = 2001


@dataclass(frozen=True)
class SampledTrajectory:
    """A joint trajectory sampled in time: ``t (M,)`` [s], ``q``, ``qd``, ``qdd`` ``(M, 6)``."""

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.t)


class JointTrajectory:
    """Smooth joint functions of time through the knots of one branch.

    Attributes:
        method: ``"poly6"``, ``"cubic"`` or ``"quintic"``.
        u_knots: ``(P,)`` normalised knot times in [0, 1]; ``q_knots``: ``(P, 6)`` [rad].
        duration: [s]; ``t_knots = u_knots * duration``.
        min_duration: the shortest duration within the velocity limits [s].
        limiting_joint: index of the joint that sets ``min_duration``.
        fit_residual: ``(6,)`` largest |q(t_k) - q_k| per joint [rad] (0 up to rounding for splines).
        degree: polynomial degree (poly6) or spline order.
    """

    def __init__(self, q_knots: ArrayLike, method: Method = "quintic", *, u_knots: ArrayLike | None = None,
                 velocity_limits: ArrayLike | None = None, duration: float | None = None,
                 margin: float = 1.0) -> None:
        """Build the joint functions.

        Args:
            q_knots: ``(P, 6)`` joint values at the accuracy points [rad], P >= 2, finite.
            method: see the module docstring.
            u_knots: ``(P,)`` strictly increasing from 0 to 1 (default: uniform).
            velocity_limits: ``(6,)`` [rad/s]; required unless ``duration`` is given.
            duration: requested duration [s]; the result is ``max(duration, min_duration)``.
            margin: factor (>= 1) on the minimum duration (1.1 keeps 10 % speed reserve).

        Raises:
            InputError: fewer than 2 knots, NaN knots, a bad method, non-increasing times,
                non-positive limits or duration.
        """
        Q = np.asarray(q_knots, dtype=float)
        if Q.ndim != 2 or Q.shape[0] < 2:
            raise InputError(f"q_knots must have shape (P >= 2, dof), got {Q.shape}")
        if not np.all(np.isfinite(Q)):
            bad = np.argwhere(~np.isfinite(Q))[0]
            raise InputError(f"q_knots[{bad[0]}, {bad[1]}] is not finite: interpolate only feasible points")
        if method not in METHODS:
            raise InputError(f"method must be one of {METHODS}, got {method!r}")
        P = len(Q)
        u = np.linspace(0, 1, P) if u_knots is None else np.asarray(u_knots, dtype=float)
        if u.shape != (P,) or not np.all(np.diff(u) > 0) or abs(u[0]) > 1e-12 or abs(u[-1] - 1) > 1e-12:
            raise InputError(f"u_knots must be ({P},) strictly increasing from 0 to 1, got {np.array2string(u)}")
        if not margin >= 1.0:
            raise InputError(f"margin must be >= 1, got {margin!r}")
        self.method, self.u_knots, self.q_knots = method, u, Q
        if method == "poly6":
            self.degree = min(6, P - 1)
            # least squares on the Chebyshev-friendly variable x = 2u - 1 (well conditioned)
            V = np.polynomial.legendre.legvander(2 * u - 1, self.degree)
            coef, *_ = np.linalg.lstsq(V, Q, rcond=None)
            self._leg = [np.polynomial.Legendre(coef[:, j], domain=[0, 1]) for j in range(Q.shape[1])]
            self._d = [[p.deriv(k) for p in self._leg] for k in (0, 1, 2)]
        elif method == "cubic":
            self.degree = 3
            self._spl = CubicSpline(u, Q, bc_type="clamped", axis=0)
            self._d = [[self._spl.derivative(k) if k else self._spl] for k in (0, 1, 2)]
        else:
            if P < 3:
                raise InputError(f"a quintic spline with clamped ends needs >= 3 knots, got {P}")
            self.degree = 5
            zero = np.zeros(Q.shape[1])
            bc = ([(1, zero), (2, zero)], [(1, zero), (2, zero)])
            spl = make_interp_spline(u, Q, k=5, bc_type=bc, axis=0)
            self._d = [[spl.derivative(k) if k else spl] for k in (0, 1, 2)]
        self.fit_residual = np.max(np.abs(self._eval_u(u, 0) - Q), axis=0)
        # time scaling
        grid = np.linspace(0, 1, _SPEED_GRID)
        peak = np.max(np.abs(self._eval_u(grid, 1)), axis=0)  # [rad per unit u]
        if velocity_limits is None:
            if duration is None:
                raise InputError("give velocity_limits or a duration")
            self.min_duration, self.limiting_joint = 0.0, -1
        else:
            v = np.asarray(velocity_limits, dtype=float)
            if v.shape != (Q.shape[1],) or not np.all(v > 0):
                raise InputError(f"velocity_limits must be ({Q.shape[1]},) and positive, got {v}")
            ratio = peak / v
            self.limiting_joint = int(np.argmax(ratio))
            self.min_duration = float(ratio.max()) * margin
        if duration is not None and not (np.isfinite(duration) and duration > 0):
            raise InputError(f"duration must be a positive number of seconds, got {duration!r}")
        self.duration = max(float(duration or 0.0), self.min_duration)
        if self.duration <= 0:  # a standing trajectory (all knots equal)
            self.duration = float(duration or 1.0)
        self.peak_speed = peak / self.duration  # (6,) [rad/s]

    @property
    def t_knots(self) -> NDArray[np.float64]:
        """Knot times [s]."""
        return self.u_knots * self.duration

    def _eval_u(self, u: NDArray[np.float64], k: int) -> NDArray[np.float64]:
        funcs = self._d[k]
        if len(funcs) == 1:  # a vector-valued spline
            return np.asarray(funcs[0](u))
        return np.stack([f(u) for f in funcs], axis=1)

    def evaluate(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Positions [rad], velocities [rad/s], accelerations [rad/s^2] at times ``t`` -> 3 x ``(M, 6)``.

        Raises:
            InputError: ``t`` outside [0, duration] or not finite.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        T = self.duration
        if t.ndim != 1 or not np.all(np.isfinite(t)) or np.any((t < -1e-9 * T) | (t > T * (1 + 1e-9))):
            raise InputError(f"times must be finite and in [0, {T:.6g}] s")
        u = np.clip(t / T, 0, 1)
        return self._eval_u(u, 0), self._eval_u(u, 1) / T, self._eval_u(u, 2) / T**2

    def sample(self, m: int = 1000) -> SampledTrajectory:
        """``m`` (>= 2) equally spaced samples over [0, duration].

        Raises:
            InputError: ``m < 2``.
        """
        if int(m) < 2:
            raise InputError(f"need at least 2 samples, got {m!r}")
        t = np.linspace(0, self.duration, int(m))
        return SampledTrajectory(t, *self.evaluate(t))


def interpolate(q_knots: ArrayLike, method: Method = "quintic", *, u_knots: ArrayLike | None = None,
                velocity_limits: ArrayLike | None = None, duration: float | None = None,
                margin: float = 1.0) -> JointTrajectory:
    """Shorthand for :class:`JointTrajectory` (same arguments, same errors)."""
    return JointTrajectory(q_knots, method, u_knots=u_knots, velocity_limits=velocity_limits,
                           duration=duration, margin=margin)
