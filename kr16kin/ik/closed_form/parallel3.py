"""Closed-form IK of 6R arms with three consecutive parallel axes, by Paden-Kahan subproblems.

Applies to 6R arms whose axes 2, 3 and 4 are parallel (Elias and Wen's ``IK_3_parallel``), with
axis 1 and axis 5 not parallel to them and axis 6 not parallel to axis 5, and, on the
reversed chain (:func:`.spherical.reversed_geometry`), to arms whose axes 3, 4 and 5 are.
UR arms (the special case with axis 1 perpendicular and axes 5, 6 meeting) keep their own
family (:mod:`.ur`), tried first.

Steps (IK-Geo's offsets ``p_ij`` between consecutive joint points as in :mod:`.spherical`, ``n``
the common direction of axes 2-4, ``R06 = R_T M_R^T``, ``p16 = p_T - R06 p6T - p01``):

1. ``(q1, q5)`` by subproblem 6 from two equations that joints 2-4 do not change: the height of
   the chain along ``n`` (``n . R1^T p16 - n . R5 p56 = n . (p12 + p23 + p34 + p45)``) and the
   angle of axis 6 to ``n`` (``n . R1^T R06 h6 - n . R5 h6 = 0``): up to 4;
2. ``theta14 = q2 + s3 q3 + s4 q4`` (``s_i`` the signs of axes 3, 4 along ``n``) by subproblem 1
   (``R(n, theta14) R5 h6 = R1^T R06 h6``);
3. ``q3`` by subproblem 3 (the distance that joints 2, 3 must span), ``q2`` by subproblem 1,
   ``q4`` from ``theta14``; ``q6`` by subproblem 1 on ``h5``.

Branch ``2 * k + e``: ``k`` the subproblem-6 solution in the order found, ``e`` the elbow. An elbow
double root (the half-angle sine of subproblem 3's pair under ``TOL.double_root``, on an exact
model) is one branch, flagged singular, as in :mod:`.opw`. At a
wrist singularity (axis 6 of the target along ``n``: ``theta14`` and ``q6`` not separately
fixed) ``q6`` keeps the caller's seed (``qw_free``; on the reversed chain it is A1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import KinematicsError
from .family import SUBPROBLEM_ROWS_PER_THREAD, FamilyType, FlatParameters, ZeroGeometry
from .spherical import _angle, compiled_inverse, forward, on_reversed_chain

__all__ = ["Parallel3Parameters", "derive", "derive_reversed", "forward", "inverse", "FAMILY", "FAMILY_REVERSED"]


@dataclass(frozen=True, eq=False)
class Parallel3Parameters(FlatParameters):
    """An arm with axes 2-4 parallel (or, ``reversed``, its reversed chain has), base frame at q = 0.

    Attributes:
        axes: ``(6, 3)`` unit joint axes (snapped: axes 3, 4 = +-axis 2).
        points: ``(6, 3)`` a point of each axis.
        tip_zero: ``(4, 4)`` tip-link pose at q = 0.
        signs: ``(s3, s4)`` directions of axes 3, 4 along axis 2.
        reversed: the model is the robot's reversed chain.
    """

    axes: NDArray[np.float64]
    points: NDArray[np.float64]
    tip_zero: NDArray[np.float64]
    signs: tuple[float, float]
    reversed: bool = False

    PRINTED = ("reversed", "axes", "points", "signs")


def derive(g: ZeroGeometry, tol: float) -> tuple[Parallel3Parameters, NDArray, NDArray]:
    """The exact three-parallel model nearest ``g`` (module docstring), identity family frames.

    Raises:
        KinematicsError: a structural check fails beyond ``tol``; the message names it.
    """
    h = g.axes / np.linalg.norm(g.axes, axis=1, keepdims=True)
    n = h[1]
    for i in (2, 3):
        a = _angle(h[i], n)
        if not a <= tol:
            raise KinematicsError(f"not three parallel axes: angle between axis 2 and axis {i + 1} "
                                  f"(measured {np.degrees(a):.6g} deg, tolerance {tol:g})")
    for i, j in ((0, 1), (4, 1), (4, 5)):
        a = _angle(h[i], h[j])
        if not a > 1e-3:
            raise KinematicsError(f"not three parallel axes: axes {i + 1} and {j + 1} are parallel too "
                                  f"(measured {np.degrees(a):.6g} deg)")
    h = h.copy()
    s3, s4 = float(np.sign(h[2] @ n)), float(np.sign(h[3] @ n))
    h[2], h[3] = s3 * n, s4 * n
    return (Parallel3Parameters(h, np.array(g.points, dtype=float), np.array(g.tip, dtype=float), (s3, s4)),
            np.eye(4), np.eye(4))


derive_reversed = on_reversed_chain(derive, "axes 5, 4, 3 as 2, 3, 4")


def kernel_fields(params: Parallel3Parameters) -> dict[str, Any]:
    """The kernel's constants (:data:`kr16kin.ik.closed_form.parallel3_kernel.LAYOUT`)."""
    o, M = params.points, params.tip_zero
    P = np.vstack([o[0], np.diff(o, axis=0), M[:3, 3] - o[5]])
    return {"H": params.axes, "P": P, "RM": M[:3, :3], "d1": float(params.axes[1] @ P[1:5].sum(0)),
            "s3": params.signs[0], "s4": params.signs[1], "reversed": float(params.reversed)}


def reach_message(params: Parallel3Parameters, T: NDArray[np.float64]) -> str:
    """Why the tip pose ``T`` has no solution."""
    return "out of reach: no geometric solution exists for this pose (subproblem 6 or 3 has no real root)"



inverse = compiled_inverse("parallel3_kernel", kernel_fields, "A6 (A1 reversed)")

#: Axes 2-4 parallel (the interface of :mod:`.family`); a wrist singularity leaves A6 free.
FAMILY = FamilyType("parallel3", "three parallel axes (2-4), subproblem decomposition", 5, derive, forward,
                    inverse, reach_message, kernel_fields, "parallel3_kernel",
                    min_rows_per_thread=SUBPROBLEM_ROWS_PER_THREAD)

#: Axes 3-5 parallel: the same on the reversed chain (A1 is then the free joint).
FAMILY_REVERSED = FamilyType("parallel3_reversed", "three parallel axes (3-5), subproblems on the reversed chain",
                             0, derive_reversed, forward, inverse, reach_message, kernel_fields, "parallel3_kernel",
                             min_rows_per_thread=SUBPROBLEM_ROWS_PER_THREAD, free_base=5)
