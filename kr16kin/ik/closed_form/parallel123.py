"""Closed-form IK of 6R arms with axes 1, 2, 3 parallel and axes 5, 6 meeting, by Paden-Kahan subproblems.

Applies to 6R arms whose first three axes are parallel (direction ``n``) and whose axes 5 and 6
meet in a point ``w`` (EAIK's class ``THREE_PARALLEL_TWO_INTERSECTING``), with axis 4 not parallel
to ``n``, ``w`` off axis 4, axes 5 and 6 not parallel and axes 1, 2 and 2, 3 not on one line;
and, on the reversed chain (:func:`.spherical.reversed_geometry`: the pose inverted, the joint
vector reversed; :data:`FAMILY_REVERSED`), to arms whose axes 4, 5, 6 are parallel and axes 1, 2
meet. The three-parallel families of :mod:`.parallel3` (axes 2-4, 3-5) and UR arms are others.

Model (:func:`derive`, product of exponentials in the robot's base frame at q = 0): axis
directions ``h_i`` (``h2 = s2 n``, ``h3 = s3 n`` after the snap), points ``o_i`` (the joint
origins; ``o5 = o6 = w``), the tip pose ``M``. Joints 5 and 6 do not move ``w``, joints 1-3 turn
about lines along ``n`` (their rotations compose to ``R(n, theta)``, ``theta = q1 + s2 q2 + s3 q3``).
With ``R06 = R_T M_R^T`` and ``w_T = T M^-1 w`` the target's ``w``:

1. ``q4`` by subproblem 4: joints 1-3 keep heights along ``n``, so
   ``n . (o4 + R(h4, q4) (w - o4)) = n . w_T``: up to 2;
2. ``q6`` by subproblem 4 and ``q5`` by subproblem 1: ``R(n, theta)`` fixes ``n``, so
   ``R5 R6 v = u`` with ``u = R4^T n``, ``v = R06^T n``; its component along ``h5``,
   ``h5 . R(h6, q6) v = h5 . u``, gives up to 2 ``q6``, then ``R(h5, q5) R6 v = u`` gives ``q5``;
3. ``theta`` by subproblem 1 on a vector perpendicular to ``n``
   (``R(n, theta) = R06 (R4 R5 R6)^T``);
4. the planar 3R arm: with ``w4 = o4 + R4 (w - o4)``,
   ``d = w_T - o1 - R(n, theta) (w4 - o3) = R1 (p12 + R2 p23)``: ``q2`` by subproblem 3 (up to 2),
   ``q1`` by subproblem 1, ``q3`` from ``theta``.

Branch ``4 a + 2 b + e``: ``a`` the ``q4`` root, ``b`` the ``q6`` root, ``e`` the elbow (``q2``).
Singularities (flagged ``singular``): axis 6 of the target along ``n`` (``v`` along ``h6``:
``q6`` and ``theta`` not separately fixed): ``q6`` keeps the caller's seed (``qw_free``, A6; on
the reversed chain A1); axis 5 along ``n`` (``u`` along ``h5``: ``q5`` and ``theta``): ``q5`` is
set to 0 (A5; on the reversed chain A2); double roots of subproblems 4 and 3 (tangent circles; on an
exact model a pair of roots whose half-angle sine is under ``TOL.double_root`` is one root, as in
:mod:`.opw`: the split that rounding in a target makes).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import KinematicsError
from .family import SUBPROBLEM_ROWS_PER_THREAD, FamilyType, FlatParameters, ZeroGeometry, closest_points
from .spherical import _angle, compiled_inverse, forward, on_reversed_chain

__all__ = ["Parallel123Parameters", "derive", "derive_reversed", "forward", "inverse", "FAMILY", "FAMILY_REVERSED"]

#: [m] below this distance a point is on a line for the family's structure (the wrist point on
#: axis 4, two of the parallel axes on one line): the subproblem chain degenerates there.
MIN_OFFSET = 1e-4


@dataclass(frozen=True, eq=False)
class Parallel123Parameters(FlatParameters):
    """An arm with axes 1-3 parallel and axes 5, 6 meeting (or, ``reversed``, its reversed chain
    has), base frame at q = 0.

    Attributes:
        axes: ``(6, 3)`` unit joint axes (snapped: axes 2, 3 = +-axis 1).
        points: ``(6, 3)`` a point of each axis (``w`` for axes 5 and 6).
        tip_zero: ``(4, 4)`` tip-link pose ``M`` at q = 0.
        wrist_point: ``(3,)`` ``w``, where axes 5 and 6 meet.
        signs: ``(s2, s3)`` directions of axes 2, 3 along axis 1.
        reversed: the model is the robot's reversed chain.
    """

    axes: NDArray[np.float64]
    points: NDArray[np.float64]
    tip_zero: NDArray[np.float64]
    wrist_point: NDArray[np.float64]
    signs: tuple[float, float]
    reversed: bool = False

    PRINTED = ("reversed", "axes", "points", "wrist_point", "signs")


def _off_line(x: NDArray, p: NDArray, h: NDArray) -> float:
    """Distance of the point ``x`` from the line ``p + t h`` (unit ``h``)."""
    d = x - p
    return float(np.linalg.norm(d - h * (h @ d)))


def derive(g: ZeroGeometry, tol: float) -> tuple[Parallel123Parameters, NDArray, NDArray]:
    """The exact model nearest ``g`` (module docstring), identity family frames.

    Raises:
        KinematicsError: a structural check fails beyond ``tol`` [rad, m] (or a degenerate one
            within :data:`MIN_OFFSET` / 1e-3 rad); the message names it and its measured value.
    """
    h = g.axes / np.linalg.norm(g.axes, axis=1, keepdims=True)
    p = np.array(g.points, dtype=float)
    n = h[0]

    def fail(what: str, value: float, unit: str, limit: float = tol) -> None:
        shown = f"{np.degrees(value):.6g} deg" if unit == "deg" else f"{value:.6g} m"
        raise KinematicsError(f"not axes 1-3 parallel with axes 5, 6 meeting: {what} (measured {shown}, "
                              f"tolerance {limit:g})")

    for i in (1, 2):
        a = _angle(h[i], n)
        if not a <= tol:
            fail(f"angle between axis 1 and axis {i + 1}", a, "deg")
    for i, j in ((3, 0), (4, 5)):
        a = _angle(h[i], h[j])
        if not a > 1e-3:
            fail(f"axes {i + 1} and {j + 1} are parallel: angle", a, "deg", 1e-3)
    a56, b56, d56 = closest_points(p[4], h[4], p[5], h[5])
    if not d56 <= tol:
        fail("axes 5 and 6 do not meet: distance", d56, "m")
    w = 0.5 * (a56 + b56)
    h = h.copy()
    s2, s3 = float(np.sign(h[1] @ n)), float(np.sign(h[2] @ n))
    h[1], h[2] = s2 * n, s3 * n
    p[4] = p[5] = w
    d = _off_line(w, p[3], h[3])
    if not d > MIN_OFFSET:  # n . w would not depend on q4 (a spherical wrist on axes 1-3 parallel)
        fail("the point where axes 5, 6 meet is on axis 4: distance", d, "m", MIN_OFFSET)
    for i in (0, 1):
        d = _off_line(p[i + 1], p[i], n)
        if not d > MIN_OFFSET:
            fail(f"axes {i + 1} and {i + 2} are one line: distance", d, "m", MIN_OFFSET)
    return (Parallel123Parameters(h, p, np.array(g.tip, dtype=float), w, (s2, s3)), np.eye(4), np.eye(4))


derive_reversed = on_reversed_chain(derive, "axes 6, 5, 4 as 1, 2, 3; 2, 1 as 5, 6")


def kernel_fields(params: Parallel123Parameters) -> dict[str, Any]:
    """The kernel's constants (:data:`kr16kin.ik.closed_form.parallel123_kernel.LAYOUT`): axes,
    points, ``w``, ``w`` in the tip frame (``wT``), ``M``'s rotation, signs, reversed."""
    M, w = params.tip_zero, params.wrist_point
    return {"H": params.axes, "O": params.points, "w": w, "wT": M[:3, :3].T @ (w - M[:3, 3]), "RM": M[:3, :3],
            "s2": params.signs[0], "s3": params.signs[1], "reversed": float(params.reversed)}


def reach_message(params: Parallel123Parameters, T: NDArray[np.float64]) -> str:
    """Why the tip pose ``T`` has no solution."""
    return ("out of reach: no geometric solution exists for this pose (subproblem 4 for A4 or A6, or "
            "subproblem 3 for the planar arm of axes 1-3, has no real root)")



inverse = compiled_inverse("parallel123_kernel", kernel_fields, "A6 (A1 reversed)")

#: Axes 1-3 parallel, axes 5, 6 meeting (the interface of :mod:`.family`); A6 free when axis 6 is along axes 1-3.
FAMILY = FamilyType("parallel123", "three parallel axes (1-3) and axes 5, 6 meeting, subproblem decomposition", 5,
                    derive, forward, inverse, reach_message, kernel_fields, "parallel123_kernel",
                    min_rows_per_thread=SUBPROBLEM_ROWS_PER_THREAD)

#: Axes 4-6 parallel, axes 1, 2 meeting: the same on the reversed chain (A1 is then the free joint).
FAMILY_REVERSED = FamilyType("parallel123_reversed",
                             "three parallel axes (4-6) and axes 1, 2 meeting, subproblems on the reversed chain",
                             0, derive_reversed, forward, inverse, reach_message, kernel_fields, "parallel123_kernel",
                             min_rows_per_thread=SUBPROBLEM_ROWS_PER_THREAD, free_base=5)
