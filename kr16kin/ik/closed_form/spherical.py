"""Closed-form IK of 6R arms with a spherical wrist at the end, by Paden-Kahan subproblems.

Applies to 6R arms whose axes 4, 5 and 6 meet in one point (the wrist centre ``W0``), with
axes 4, 5 and 5, 6 not parallel, and the first three axes of one of five kinds (Elias and
Wen, "IK-Geo: unified robot inverse kinematics using subproblem decomposition", 2022; their
``IK_spherical``, ``IK_spherical_2_parallel``, ``IK_spherical_2_intersecting``; modes 3, 4 are
EAIK's first-two-parallel and second-two-intersecting classes):

* mode ``0`` general (axes 1, 2 and 2, 3 not parallel): ``(q1, q2, q3)`` by subproblem 5 (a
  quartic, up to 4 solutions);
* mode ``1`` axes 2 and 3 parallel: ``q1`` by subproblem 4 (the wrist centre's height along
  axis 2 is fixed), ``q3`` by subproblem 3 (its distance from axis 2), ``q2`` by subproblem 1;
* mode ``2`` axes 1 and 2 intersecting: ``q3`` by subproblem 3 (the wrist centre's distance
  from the intersection), ``(q1, q2)`` by subproblem 2;
* mode ``3`` axes 1 and 2 parallel (EAIK's ``SPHERICAL_FIRST_TWO_PARALLEL``): ``q3`` by subproblem 4
  (joints 1, 2 keep the wrist centre's height along axis 1), ``q2`` by subproblem 3 (its distance
  from axis 1), ``q1`` by subproblem 1;
* mode ``4`` axes 2 and 3 intersecting in ``O`` (and modes 1-3 do not apply; mode 0's subproblem 5
  degenerates here: the wrist centre's distance from ``O`` does not depend on ``q2, q3``): ``q1``
  by subproblem 3 (``|R(h1, q1) p_1O - p16| = |p_OW|``, ``p_1O`` joint 1's origin to ``O``, ``p_OW``
  ``O`` to ``W0``), ``(q2, q3)`` by subproblem 2 (``R(h2, q2) R(h3, q3) p_OW = R(h1, q1)^T p16 - p_1O``);

then the wrist: ``q5`` by subproblem 4 (``h4 . R36 h6 = h4 . R5 h6``), ``q4`` and ``q6`` by
subproblem 1. OPW arms are spherical-wrist arms too, but :mod:`.detect` tries OPW first.
Arms whose axes 1, 2, 3 meet instead (the reversed form) are solved on the reversed chain
(:func:`reversed_geometry`: the pose inverted, the joint vector reversed; :data:`FAMILY_REVERSED`).

Model (:func:`derive`, product of exponentials in the robot's base frame at q = 0): axis
directions ``h_i`` and points ``o_i`` (the joint origins; ``o4 = o5 = o6 = W0`` after the snap,
``o1 = o2`` = the intersection in mode 2, ``o2 = o3 = O`` in mode 4), the tip pose ``M``. IK-Geo's offsets follow:
``p01 = o1``, ``p12 = o2 - o1``, ``p23 = o3 - o2``, ``p34 = W0 - o3``, ``p6T = M_t - W0``, and the
rotation to solve is ``R06 = R_T M_R^T``. Wrist centre of a tip pose: ``p_T - R06 p6T``.

Branch ``k`` of the ``(N, 8, 6)`` output is ``2 * position + wrist``: ``position`` indexes the
up to 4 solutions of ``(q1, q2, q3)`` (mode 1: ``2 * shoulder + elbow``; mode 2: ``2 * elbow +
shoulder``; mode 3: ``2 * q3 root + q2 root``; mode 4: ``2 * q1 root + (q2, q3) root``; mode 0: the quartic's real roots in the order
found, so slots are not labels).
NaN marks a branch that does not exist. Mode 0 branches are Newton-refined on the exact
chain in the kernel (the quartic's roots carry its conditioning).

Singularities (the branches flagged singular): at a wrist singularity (axis 6 along axis 4:
``q4 + q6`` alone is fixed), ``q4`` keeps the caller's seed (``qw_free``) and ``q6`` closes the
rotation. The wrist centre on axis 1 (within ``TOL.exact``) in modes 1, 3 and 4 leaves ``q1`` free
(turning about axis 1 changes neither its height along axis 2 in mode 1, nor its height along axes 1, 2 and
distance from them in mode 3, nor its distance from ``O`` in mode 4): it keeps the caller's seed
(``q1_free``; in a batch 0), or, where the wrist (axes not orthogonal) cannot reach the orientation from
there, the nearest ``q1`` from which it can (``q5`` at an end of its range). In mode 2 (``(q1, q2)`` free)
it gives no solution and the reach message says so: there the wrist centre reaches axis 1 only at
isolated points of it (its distance from the intersection fixes ``q3``, and ``q2`` must then turn it onto
the axis).
"""

from __future__ import annotations

import importlib
import math

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import KinematicsError
from ...poses import axis_angle_matrices
from .family import SUBPROBLEM_ROWS_PER_THREAD, FamilyType, FlatParameters, ZeroGeometry, closest_points

__all__ = ["SphericalParameters", "derive", "derive_reversed", "reversed_geometry", "forward", "poe_forward", "inverse", "FAMILY",
           "FAMILY_REVERSED", "MODES"]

#: [m] modes 3, 4: closer than this, axes 1, 2 are one line or the wrist centre is on axis 3 (mode 3), or the
#: point where axes 2, 3 meet is on axis 1 or the wrist centre on axis 3 (mode 4): degenerate.
MIN_OFFSET = 1e-4

#: What each mode's first three axes are.
MODES = ("general (subproblem 5)", "axes 2, 3 parallel", "axes 1, 2 intersecting", "axes 1, 2 parallel",
         "axes 2, 3 intersecting")


@dataclass(frozen=True, eq=False)
class SphericalParameters(FlatParameters):
    """A spherical-wrist arm in its base frame at q = 0 (derived by :func:`derive`).

    Attributes:
        mode: 0, 1, 2, 3 or 4 (:data:`MODES`).
        axes: ``(6, 3)`` unit joint axes (snapped: axis 3 = +-axis 2 in mode 1, axis 2 = +-axis 1 in mode 3).
        points: ``(6, 3)`` a point of each axis (``W0`` for axes 4-6; the intersection for axes 1, 2 in
            mode 2, for axes 2, 3 in mode 4).
        tip_zero: ``(4, 4)`` tip-link pose ``M`` at q = 0.
        wrist_point: ``(3,)`` ``W0``.
        reversed: the model is the robot's reversed chain (axes 1-3 meet: :func:`derive_reversed`);
            ``axes``, ``points``, ``tip_zero`` are then the reversed arm's.
    """

    mode: int
    axes: NDArray[np.float64]
    points: NDArray[np.float64]
    tip_zero: NDArray[np.float64]
    wrist_point: NDArray[np.float64]
    reversed: bool = False

    PRINTED = ("mode", "reversed", "axes", "points", "wrist_point")


def _angle(u: NDArray, v: NDArray) -> float:
    a = float(np.arctan2(np.linalg.norm(np.cross(u, v)), u @ v))
    return min(a, np.pi - a)


def _meet(p: NDArray, h: NDArray) -> tuple[NDArray, float]:
    """The point nearest the lines ``p_i + t h_i`` (least squares) and its largest distance to one."""
    A = sum(np.eye(3) - np.outer(hi, hi) for hi in h)
    b = sum((np.eye(3) - np.outer(hi, hi)) @ pi for pi, hi in zip(p, h))
    W = np.linalg.solve(A, b)
    d = max(float(np.linalg.norm((np.eye(3) - np.outer(hi, hi)) @ (W - pi))) for pi, hi in zip(p, h))
    return W, d


def derive(g: ZeroGeometry, tol: float) -> tuple[SphericalParameters, NDArray, NDArray]:
    """The exact spherical-wrist model nearest ``g`` (module docstring), identity family frames.

    Raises:
        KinematicsError: a structural check fails beyond ``tol`` [rad, m]; the message names it
            and its measured value.
    """
    h = g.axes / np.linalg.norm(g.axes, axis=1, keepdims=True)
    p = np.array(g.points, dtype=float)

    def fail(what: str, value: float, unit: str) -> None:
        shown = f"{np.degrees(value):.6g} deg" if unit == "deg" else f"{value:.6g} m"
        raise KinematicsError(f"not a spherical-wrist arm: {what} (measured {shown}, tolerance {tol:g})")

    for i, j in ((3, 4), (4, 5)):
        a = _angle(h[i], h[j])
        if not a > 1e-3:
            fail(f"axes {i + 1} and {j + 1} are parallel: angle", a, "deg")
    W0, gap = _meet(p[3:], h[3:])
    if not gap <= tol:
        fail("axes 4, 5, 6 do not meet in one point: largest distance to their nearest point", gap, "m")
    h = h.copy()
    p[3:] = W0
    if _angle(h[1], h[2]) <= tol:
        a = _angle(h[0], h[1])
        if not a > 1e-3:
            fail("axes 1, 2 and 3 are all parallel: angle between axes 1 and 2", a, "deg")
        mode = 1
        h[2] = np.sign(h[2] @ h[1]) * h[1]
    else:
        a12, b12, d12 = closest_points(p[0], h[0], p[1], h[1])
        if _angle(h[0], h[1]) > 1e-3 and d12 <= tol:
            mode = 2
            p[0] = p[1] = 0.5 * (a12 + b12)
        elif _angle(h[0], h[1]) <= tol:
            mode = 3
            h[1] = np.sign(h[1] @ h[0]) * h[0]
            d = float(np.linalg.norm(np.cross(p[1] - p[0], h[0])))
            if not d > MIN_OFFSET:
                fail("axes 1 and 2 are parallel and one line: distance", d, "m")
            d = float(np.linalg.norm(np.cross(W0 - p[2], h[2])))
            if not d > MIN_OFFSET:  # its height along axis 1 would not depend on q3
                fail("axes 1 and 2 are parallel and the wrist centre is on axis 3: distance", d, "m")
        elif _angle(h[1], h[2]) > 1e-3 and closest_points(p[1], h[1], p[2], h[2])[2] <= tol:
            mode = 4
            a23, b23, _ = closest_points(p[1], h[1], p[2], h[2])
            p[1] = p[2] = 0.5 * (a23 + b23)
            d = float(np.linalg.norm(np.cross(p[1] - p[0], h[0])))
            if not d > MIN_OFFSET:  # its distance from the wrist centre would not depend on q1
                fail("axes 2 and 3 meet on axis 1: distance", d, "m")
            d = float(np.linalg.norm(np.cross(W0 - p[2], h[2])))
            if not d > MIN_OFFSET:  # q3 would not move the wrist centre
                fail("axes 2 and 3 meet and the wrist centre is on axis 3: distance", d, "m")
        else:
            mode = 0
            for i, j in ((0, 1), (1, 2)):
                a = _angle(h[i], h[j])
                if not a > 1e-3:
                    fail(f"axes {i + 1} and {j + 1} are parallel (and axes 2, 3 are not): angle", a, "deg")
    return SphericalParameters(mode, h, p, np.array(g.tip, dtype=float), W0), np.eye(4), np.eye(4)


def reversed_geometry(g: ZeroGeometry) -> ZeroGeometry:
    """The reversed chain of ``g``: with ``N = M^-1``, ``T^-1 = [N E6(q6)^-1 N^-1] ... [N E1(q1)^-1 N^-1] N``,
    so joint ``j`` of the reversed arm is joint ``7 - j`` with its line moved by ``N`` and its axis
    negated (same joint value), and the reversed arm's tip at q = 0 is ``N``: its FK at the
    reversed joint vector is the inverse of the robot's."""
    N = np.linalg.inv(g.tip)
    axes = -(N[:3, :3] @ g.axes[::-1].T).T
    points = (N[:3, :3] @ g.points[::-1].T).T + N[:3, 3]
    return ZeroGeometry(points, axes, N)


def derive_reversed(g: ZeroGeometry, tol: float) -> tuple[SphericalParameters, NDArray, NDArray]:
    """The spherical-wrist model of the reversed chain (axes 1, 2, 3 of the robot meet): see
    :func:`reversed_geometry`; identity family frames.

    Raises:
        KinematicsError: the reversed chain is not of the family beyond ``tol``.
    """
    try:
        params = derive(reversed_geometry(g), tol)[0]
    except KinematicsError as exc:
        raise KinematicsError(str(exc).replace("not a spherical-wrist arm: axes 4, 5, 6",
                                               "axes 1, 2, 3 do not form a spherical base: axes 3, 2, 1")
                              .replace("not a spherical-wrist arm", "reversed chain")) from None
    return (SphericalParameters(params.mode, params.axes, params.points, params.tip_zero, params.wrist_point, True),
            np.eye(4), np.eye(4))


def forward(params: Any, q: ArrayLike) -> NDArray[np.float64]:
    """Tip pose(s) of the (snapped) model by the product of exponentials: ``(6,)`` -> ``(4, 4)``,
    ``(N, 6)`` -> ``(N, 4, 4)``; a reversed model's pose is inverted back. Independent of Pinocchio.
    The ``forward`` of every subproblem family (``params``: ``axes``, ``points``, ``tip_zero``, ``reversed``)."""
    return poe_forward(params.axes, params.points, params.tip_zero, q, params.reversed)


def on_reversed_chain(derive: Callable[[ZeroGeometry, float], tuple[Any, NDArray, NDArray]],
                      renaming: str) -> Callable[[ZeroGeometry, float], tuple[Any, NDArray, NDArray]]:
    """A family's ``derive_reversed``: ``derive`` on the reversed chain (:func:`reversed_geometry`), the
    parameters marked ``reversed``, identity family frames; a refusal names the chain's joints as
    ``renaming`` says (e.g. ``"axes 5, 4, 3 as 2, 3, 4"``)."""

    def derive_reversed(g: ZeroGeometry, tol: float) -> tuple[Any, NDArray, NDArray]:
        try:
            params = derive(reversed_geometry(g), tol)[0]
        except KinematicsError as exc:
            raise KinematicsError(f"reversed chain ({renaming}): {exc}") from None
        return dataclasses.replace(params, reversed=True), np.eye(4), np.eye(4)

    derive_reversed.__doc__ = f"""The family's ``derive`` on the reversed chain ({renaming}).

        Raises:
            KinematicsError: the reversed chain does not fit beyond ``tol``.
        """
    return derive_reversed


def poe_forward(axes: NDArray, points: NDArray, tip_zero: NDArray, q: ArrayLike, reversed_chain: bool = False,
                ) -> NDArray[np.float64]:
    """Product of exponentials of lines ``(axes, points)`` (base frame at q = 0) ending at
    ``tip_zero``; with ``reversed_chain`` the inverse pose at the reversed joint vector."""
    a = np.asarray(q, dtype=float)
    Q = np.atleast_2d(a)
    if reversed_chain:
        Q = Q[:, ::-1]
    R = np.broadcast_to(np.eye(3), (len(Q), 3, 3))
    t = np.zeros((len(Q), 3))
    for i in range(6):
        Ri = axis_angle_matrices(axes[i], Q[:, i])
        o = points[i]
        t = t + R @ o - np.einsum("nij,nj->ni", R, Ri @ o)
        R = R @ Ri
    out = np.zeros((len(Q), 4, 4))
    out[:, :3, :3] = R @ tip_zero[:3, :3]
    out[:, :3, 3] = R @ tip_zero[:3, 3] + t
    out[:, 3, 3] = 1.0
    if reversed_chain:
        out = np.linalg.inv(out)
    return out[0] if a.ndim == 1 else out


def kernel_fields(params: SphericalParameters) -> dict[str, Any]:
    """The kernel's constants (:data:`kr16kin.ik.closed_form.spherical_kernel.LAYOUT`, names as in
    the module docstring)."""
    h, o, M, W0 = params.axes, params.points, params.tip_zero, params.wrist_point
    p12, p23, p34 = o[1] - o[0], o[2] - o[1], W0 - o[2]
    return {"mode": float(params.mode), "H": h, "p01": o[0], "p12": p12, "p23": p23, "p34": p34,
            "p6T": M[:3, 3] - W0, "RM": M[:3, :3], "d2": float(h[1] @ (p12 + p23 + p34)),
            "reversed": float(params.reversed)}


def compiled_inverse(kernel_module: str, kernel_fields: Callable[[Any], dict[str, Any]],
                     free: str) -> Callable[..., tuple[NDArray[np.float64], NDArray[np.bool_]]]:
    """The interface's ``inverse`` of a subproblem family: the compiled ``raw`` of the sibling module
    ``kernel_module`` pose by pose (no separate numpy copy; the tests check it against IK-Geo's
    published cases and against EAIK), with the constants ``kernel_fields(params)``; ``free`` names
    the joint ``qw_free`` seeds."""

    def inverse(params: Any, T: ArrayLike, *, q1_free: ArrayLike | float = 0.0,
                qw_free: ArrayLike | float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        kernel = importlib.import_module(f"{__package__}.{kernel_module}")
        c = importlib.import_module(f"{__package__}.spherical_kernel").constants(kernel_fields(params), kernel.LAYOUT)
        T = np.ascontiguousarray(np.asarray(T, dtype=float).reshape(-1, 4, 4))
        qw = np.broadcast_to(np.asarray(qw_free, dtype=float), (len(T),))
        q1 = np.broadcast_to(np.asarray(q1_free, dtype=float), (len(T),))
        Q = np.full((len(T), 8, 6), np.nan)
        sing = np.zeros((len(T), 8), bool)
        v = np.empty(8, bool)
        for n in range(len(T)):
            kernel.raw(c, T[n], float(q1[n]), float(qw[n]), Q[n], v, sing[n])
        return Q, sing

    inverse.__doc__ = f"""Every geometric branch for tip poses ``T`` (``(N, 4, 4)`` or ``(4, 4)``, base frame,
        no tool): the compiled :func:`kr16kin.ik.closed_form.{kernel_module}.raw` pose by pose.

        Args:
            params: the arm's parameters (the family's ``derive``).
            q1_free: the value [rad] A1 keeps where it is free (spherical wrist, modes 1, 3, 4, the wrist centre
                on axis 1; scalar or ``(N,)``); unused by the other families.
            qw_free: the value [rad] {free} keeps at a singularity (scalar or ``(N,)``).

        Returns:
            ``(Q, singular)``: ``(N, 8, 6)`` [rad] wrapped to (-pi, pi], NaN rows for missing branches;
            ``(N, 8)`` within ``TOL.singular`` of a singularity.
        """
    return inverse


def reach_message(params: SphericalParameters, T: NDArray[np.float64]) -> str:
    """Why the tip pose ``T`` has no solution: the wrist centre's position decides."""
    # in floats (this is the message of every unreachable pose; numpy's per-call overhead dominated it)
    (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = T.reshape(4, 4)[:3].tolist()
    if params.reversed:  # the inverse pose (R^T, -R^T p): the reversed chain's target
        r01, r02, r10, r12, r20, r21 = r10, r20, r01, r21, r02, r12
        px, py, pz = (-(r00 * px + r01 * py + r02 * pz), -(r10 * px + r11 * py + r12 * pz),
                      -(r20 * px + r21 * py + r22 * pz))
    M = params.tip_zero
    dx, dy, dz = (M[:3, :3].T @ (M[:3, 3] - params.wrist_point)).tolist()  # W0 in the tip frame, negated
    w = (px - (r00 * dx + r01 * dy + r02 * dz), py - (r10 * dx + r11 * dy + r12 * dz),
         pz - (r20 * dx + r21 * dy + r22 * dz))
    (hx, hy, hz), (ox, oy, oz) = params.axes[0].tolist(), params.points[0].tolist()
    vx, vy, vz = w[0] - ox, w[1] - oy, w[2] - oz
    off = math.sqrt((hy * vz - hz * vy) ** 2 + (hz * vx - hx * vz) ** 2 + (hx * vy - hy * vx) ** 2)
    centre = "base centre (where axes 1-3 meet, seen from the tip)" if params.reversed else "wrist centre"
    if params.mode == 2 and off < 1e-9:  # modes 1, 3, 4 solve it (q1 the seed's)
        return (f"the {centre} lies on axis 1: A1 (and with it the rest of the arm) has a continuum of "
                "solutions, none is returned")
    return (f"out of reach: no arm configuration places the {centre} at {[round(x, 4) for x in w]} m "
            f"(distance {math.sqrt(vx * vx + vy * vy + vz * vz):.4g} m from axis 1's point)")



inverse = compiled_inverse("spherical_kernel", kernel_fields, "A4 (A3 reversed)")

#: The spherical-wrist family (the interface of :mod:`.family`).
FAMILY = FamilyType("spherical", "spherical wrist (axes 4-6 meet), subproblem decomposition", 3, derive, forward,
                    inverse, reach_message, kernel_fields, "spherical_kernel",
                    min_rows_per_thread=SUBPROBLEM_ROWS_PER_THREAD)

#: Axes 1-3 meet: the same closed form on the reversed chain (A3 is the joint a singularity leaves free).
FAMILY_REVERSED = FamilyType("spherical_reversed", "spherical base (axes 1-3 meet), subproblems on the reversed chain",
                             2, derive_reversed, forward, inverse, reach_message, kernel_fields, "spherical_kernel",
                             min_rows_per_thread=SUBPROBLEM_ROWS_PER_THREAD, free_base=5)
