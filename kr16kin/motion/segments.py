"""Timing a planned joint path: every straight segment from rest to rest (TOPP-RA), joined.

A path planned around a cell (:func:`kr16kin.plan.plan`) is a polyline in joint space whose
straight segments were checked for collisions; a smooth curve through its waypoints would cut
the corners, off the checked segments. :func:`time_segments` times each segment on its own,
from rest to rest, time-optimally under the velocity, acceleration and torque limits with the
payload (:func:`kr16kin.motion.timing.time_optimal`, the straight segment as its curve), and
joins them: the arm stops at every waypoint, as a KRL ``PTP`` with an exact stop does.

The :class:`SegmentedTrajectory` has the trajectory interface (``duration``, ``evaluate(t)``,
``sample(m)``, ``t_knots``: the arrival time at each waypoint), so the viewer, the torques and
the checks take it unchanged. SI units, radians.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..dynamics import Payload
from ..errors import InputError
from .interpolation import SampledTrajectory
from .limits import MAX_SAMPLES, check_count
from .timing import TimeOptimalTrajectory, time_optimal

if TYPE_CHECKING:
    from ..chain.model import Arm

__all__ = ["SegmentedTrajectory", "time_segments"]


class SegmentedTrajectory:
    """Waypoints ``(N, 6)`` joined by straight segments, each timed from rest to rest.

    Attributes:
        waypoints: ``(N, 6)`` [rad]. segments: the ``N - 1`` :class:`TimeOptimalTrajectory` of the segments.
        t_knots: ``(N,)`` arrival time at each waypoint [s] (``t_knots[0] = 0``). payload: the load timed with.
    """

    def __init__(self, waypoints: NDArray[np.float64], segments: list[TimeOptimalTrajectory],
                 payload: Payload | None) -> None:
        self.waypoints, self.segments, self.payload = waypoints, segments, payload
        self.t_knots = np.concatenate([[0.0], np.cumsum([s.duration for s in segments])])

    @property
    def duration(self) -> float:
        return float(self.t_knots[-1])

    @property
    def peak_ratio(self) -> float:
        """The largest ratio to any limit over every segment's dense check (1 = a limit reached)."""
        return max(s.ratios.peak for s in self.segments if s.ratios is not None)

    def evaluate(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Positions [rad], velocities [rad/s], accelerations [rad/s^2] at times ``t`` -> 3 x ``(M, 6)``.

        Raises:
            InputError: ``t`` outside [0, duration] or not finite.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        T = self.duration
        if t.ndim != 1 or not np.all(np.isfinite(t)) or np.any((t < -1e-9 * T) | (t > T * (1 + 1e-9))):
            raise InputError(f"times must be finite and in [0, {T:.6g}] s")
        k = np.clip(np.searchsorted(self.t_knots, t, side="right") - 1, 0, len(self.segments) - 1)
        out = [np.zeros((len(t), self.waypoints.shape[1])) for _ in range(3)]
        for i in np.unique(k):
            m = k == i
            seg = self.segments[i]
            for o, x in zip(out, seg.evaluate(np.clip(t[m] - self.t_knots[i], 0.0, seg.duration))):
                o[m] = x
        return out[0], out[1], out[2]

    def sample(self, m: int = 1000) -> SampledTrajectory:
        """``m`` (>= 2) equally spaced samples over [0, duration].

        Raises:
            InputError: ``m`` < 2.
        """
        m = check_count(m, "samples", 2, MAX_SAMPLES)
        t = np.linspace(0.0, self.duration, int(m))
        return SampledTrajectory(t, *self.evaluate(t))

    def summary(self) -> str:
        """One line: the duration, that it stops at every waypoint, what limited it."""
        p = self.payload.mass if self.payload is not None else 0.0
        return (f"time-optimal, stopping at each of {len(self.waypoints)} waypoints: {self.duration:.3f} s "
                f"(payload {p:g} kg, velocity, acceleration and torque limits)")

    def to_dict(self) -> dict[str, Any]:
        return {"duration_s": self.duration, "t_knots_s": self.t_knots.tolist(), "peak_ratio": self.peak_ratio,
                "payload": self.payload.to_dict() if self.payload else None,
                "segments": [s.to_dict() for s in self.segments]}


def time_segments(robot: Arm, waypoints: ArrayLike, *, payload: Payload | None = None,
                  **options: Any) -> SegmentedTrajectory:
    """Time the polyline through ``waypoints`` ``(N >= 2, 6)`` [rad], segment by segment (module docstring).

    ``options`` go to :func:`kr16kin.motion.timing.time_optimal` (limits, ``gridpoints``).

    Raises:
        InputError: fewer than 2 waypoints, a wrong shape, two equal consecutive waypoints.
        InfeasibleTimingError: a segment cannot be timed within the torque limits.
    """
    P = np.asarray(waypoints, dtype=float)
    if P.ndim != 2 or P.shape[1] != robot.dof or len(P) < 2 or not np.isfinite(P).all():
        raise InputError(f"waypoints must be a finite (N >= 2, {robot.dof}) array [rad], got shape {P.shape}")
    segments = []
    for i, (a, b) in enumerate(zip(P[:-1], P[1:])):
        if np.array_equal(a, b):
            raise InputError(f"waypoints {i} and {i + 1} are the same configuration: nothing to time between them")
        segments.append(time_optimal(robot, np.array([a, b]), payload=payload, **options))
    return SegmentedTrajectory(P, segments, payload)
