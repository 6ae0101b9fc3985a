"""Joint interpolation through accuracy points, and time scaling to the velocity limits.

The paper (Section 7) interpolates the joint angles found at the 21 accuracy points with a
6th-order polynomial per joint and feeds those functions to ADAMS as motor inputs. Here a
joint trajectory is ``q(t) = f(sigma(t / T))``: a *geometric* interpolant ``f(u)`` through the
knots ``(u_k, q_k)`` (``u_k`` by default the accuracy points' arc-length parameters ``s_k``),
composed with a *time law* ``sigma`` from [0, 1] onto [0, 1], so that the curve the flange
follows does not depend on the timing. Interpolants, per joint:

* ``"poly6"``: one polynomial of degree ``min(6, P - 1)`` over the whole path, least-squares
  fitted (Legendre basis). With more than 7 points it cannot pass through them all; its largest
  miss at the knots is reported as ``fit_residual`` (per joint, rad): what the paper's choice costs.
* ``"cubic"``: a C2 cubic spline through the points (not-a-knot ends, scipy ``CubicSpline``).
* ``"quintic"``: a C4 quintic spline through the points (scipy ``make_interp_spline``, ``k=5``;
  degree ``min(5, P - 1)`` with fewer than 6 points).

Time laws: ``"rest"`` (default) ``sigma = 10 tau^3 - 15 tau^4 + 6 tau^5``, starting and ending
at rest (zero velocity and acceleration); ``"uniform"`` ``sigma = tau`` (the paper's use: the
polynomial in time itself; velocity jumps at both ends).

Time scaling: ``qd = f'(sigma) sigma' / T``, so the shortest duration ``T`` for which no joint
exceeds ``robot.velocity_limits`` is ``max_j max_tau |f_j'(sigma) sigma'| / v_j`` (measured on a
dense grid, times ``margin`` >= 1); a longer requested duration is kept.
:meth:`JointTrajectory.sample` gives a :class:`SampledTrajectory` with ``t``, ``q``, ``qd``,
``qdd`` (what the viewer, verification and dynamics consume). SI units, radians.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline, make_interp_spline

from ..errors import InputError
from ..joints import SampledTrajectory

__all__ = ["Method", "TimeLaw", "METHODS", "JointTrajectory", "SampledTrajectory", "interpolate"]

Method = Literal["poly6", "cubic", "quintic"]
METHODS: tuple[str, ...] = ("poly6", "cubic", "quintic")

#: Grid on which the peak joint speed is measured for the time scaling.
_SPEED_GRID = 2001


TimeLaw = Literal["rest", "uniform"]


def check_times(t: ArrayLike, duration: float) -> NDArray[np.float64]:
    """``t`` as a ``(M,)`` array of times in ``[0, duration]`` [s] (up to rounding).

    Raises:
        InputError: ``t`` outside [0, duration] or not finite.
    """
    a = np.atleast_1d(np.asarray(t, dtype=float))
    T = duration
    if a.ndim != 1 or not np.all(np.isfinite(a)) or np.any((a < -1e-9 * T) | (a > T * (1 + 1e-9))):
        raise InputError(f"times must be finite and in [0, {T:.6g}] s")
    return a


def _law(tau: NDArray[np.float64], law: str) -> tuple[NDArray, NDArray, NDArray]:
    """``sigma, dsigma/dtau, d2sigma/dtau2`` of a time law."""
    if law == "uniform":
        return tau, np.ones_like(tau), np.zeros_like(tau)
    t2 = tau * tau
    return t2 * tau * (10 - 15 * tau + 6 * t2), 30 * t2 * (1 - tau) ** 2, 60 * tau * (1 - tau) * (1 - 2 * tau)


class JointTrajectory:
    """Smooth joint functions of time through the knots of one branch.

    Attributes:
        method: ``"poly6"``, ``"cubic"`` or ``"quintic"``; ``timing``: ``"rest"`` or ``"uniform"``.
        u_knots: ``(P,)`` knot parameters in [0, 1]; ``q_knots``: ``(P, 6)`` [rad].
        duration: [s]; ``t_knots``: the times [s] at which ``sigma = u_k``.
        min_duration: the shortest duration within the velocity limits [s].
        limiting_joint: index of the joint that sets ``min_duration`` (-1 without limits).
        fit_residual: ``(6,)`` largest |f(u_k) - q_k| per joint [rad] (rounding level for splines).
        degree: polynomial degree (poly6) or spline degree.
        peak_speed: ``(6,)`` largest |qd| per joint at ``duration`` [rad/s].
    """

    def __init__(self, q_knots: ArrayLike, method: Method = "quintic", *, u_knots: ArrayLike | None = None,
                 velocity_limits: ArrayLike | None = None, duration: float | None = None,
                 margin: float = 1.0, timing: TimeLaw = "rest") -> None:
        """Build the joint functions.

        Args:
            q_knots: ``(P, 6)`` joint values at the accuracy points [rad], P >= 2, finite.
            method: see the module docstring.
            u_knots: ``(P,)`` strictly increasing from 0 to 1 (default: uniform).
            velocity_limits: ``(6,)`` [rad/s]; required unless ``duration`` is given.
            duration: requested duration [s]; the result is ``max(duration, min_duration)``.
            margin: factor (>= 1) on the minimum duration (1.1 keeps 10 % speed reserve).
            timing: the time law, ``"rest"`` or ``"uniform"``.

        Raises:
            InputError: fewer than 2 knots, NaN knots, a bad method or timing, non-increasing
                knots, non-positive limits or duration.
        """
        Q = np.asarray(q_knots, dtype=float)
        if Q.ndim != 2 or Q.shape[0] < 2:
            raise InputError(f"q_knots must have shape (P >= 2, dof), got {Q.shape}")
        if not np.all(np.isfinite(Q)):
            bad = np.argwhere(~np.isfinite(Q))[0]
            raise InputError(f"q_knots[{bad[0]}, {bad[1]}] is not finite: interpolate only feasible points")
        if method not in METHODS:
            raise InputError(f"method must be one of {METHODS}, got {method!r}")
        if timing not in ("rest", "uniform"):
            raise InputError(f"timing must be 'rest' or 'uniform', got {timing!r}")
        P = len(Q)
        u = np.linspace(0, 1, P) if u_knots is None else np.asarray(u_knots, dtype=float)
        if u.shape != (P,) or not np.all(np.diff(u) > 0) or abs(u[0]) > 1e-12 or abs(u[-1] - 1) > 1e-12:
            raise InputError(f"u_knots must be ({P},) strictly increasing from 0 to 1, got {np.array2string(u)}")
        if not margin >= 1.0:
            raise InputError(f"margin must be >= 1, got {margin!r}")
        self.method, self.timing, self.u_knots, self.q_knots = method, timing, u, Q
        if method == "poly6":
            self.degree = min(6, P - 1)
            V = np.polynomial.legendre.legvander(2 * u - 1, self.degree)  # well conditioned on [-1, 1]
            coef, *_ = np.linalg.lstsq(V, Q, rcond=None)
            leg = [np.polynomial.Legendre(coef[:, j], domain=[0, 1]) for j in range(Q.shape[1])]
            self._f = [[p.deriv(k) for p in leg] for k in (0, 1, 2)]
        elif method == "cubic":
            self.degree = 3 if P > 2 else 1
            spl = CubicSpline(u, Q, bc_type="not-a-knot", axis=0)
            self._f = [[spl.derivative(k) if k else spl] for k in (0, 1, 2)]
        else:
            self.degree = min(5, P - 1)
            spl = make_interp_spline(u, Q, k=self.degree, axis=0)
            def zero(x: ArrayLike) -> NDArray[np.float64]:  # f'' of a 2-knot (linear) spline
                return np.zeros((np.size(x), Q.shape[1]))

            self._f = [[spl.derivative(k) if k <= self.degree else zero] if k else [spl] for k in (0, 1, 2)]
        self.fit_residual = np.max(np.abs(self._eval(u, 0) - Q), axis=0)
        tau = np.linspace(0, 1, _SPEED_GRID)
        sg, s1, _ = _law(tau, timing)
        peak = np.max(np.abs(self._eval(sg, 1) * s1[:, None]), axis=0)  # [rad per unit tau]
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
        self._tau_knots = self._invert_law(u)

    def time_at(self, u: ArrayLike) -> NDArray[np.float64]:
        """Times [s] at which the trajectory is at parameters ``u`` (in [0, 1]) of its curve."""
        return self._invert_law(np.clip(np.atleast_1d(np.asarray(u, dtype=float)), 0, 1)) * self.duration

    def _invert_law(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """``tau`` with ``sigma(tau) = u`` (monotone law: Newton from a table)."""
        if self.timing == "uniform":
            return u.copy()
        grid = np.linspace(0, 1, 4001)
        tau = np.interp(u, _law(grid, "rest")[0], grid)
        for _ in range(4):
            sg, s1, _ = _law(tau, "rest")
            step = np.divide(sg - u, s1, out=np.zeros_like(tau), where=s1 > 1e-12)
            tau = np.clip(tau - step, 0, 1)
        return tau

    @property
    def t_knots(self) -> NDArray[np.float64]:
        """Knot times [s]: ``q(t_k) = f(u_k)``."""
        return self._tau_knots * self.duration

    def _eval(self, u: NDArray[np.float64], k: int) -> NDArray[np.float64]:
        funcs = self._f[k]
        if len(funcs) == 1:  # a vector-valued spline
            return np.asarray(funcs[0](u))
        return np.stack([f(u) for f in funcs], axis=1)

    def evaluate(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Positions [rad], velocities [rad/s], accelerations [rad/s^2] at times ``t`` -> 3 x ``(M, 6)``.

        Raises:
            InputError: ``t`` outside [0, duration] or not finite.
        """
        t = check_times(t, self.duration)
        T = self.duration
        sg, s1, s2 = _law(np.clip(t / T, 0, 1), self.timing)
        f1 = self._eval(sg, 1)
        q = self._eval(sg, 0)
        qd = f1 * (s1 / T)[:, None]
        qdd = self._eval(sg, 2) * (s1 * s1 / T**2)[:, None] + f1 * (s2 / T**2)[:, None]
        return q, qd, qdd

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
                margin: float = 1.0, timing: TimeLaw = "rest") -> JointTrajectory:
    """Shorthand for :class:`JointTrajectory` (same arguments, same errors)."""
    return JointTrajectory(q_knots, method, u_knots=u_knots, velocity_limits=velocity_limits,
                           duration=duration, margin=margin, timing=timing)
