"""Closed-form kinematics of ortho-parallel-base, spherical-wrist (OPW) arms.

The parametrisation is that of Brandstötter, Angerer and Hofbaur, "An Analytical
Solution of the Inverse Kinematics Problem of Industrial Serial Manipulators with an
Ortho-parallel Basis and a Spherical Wrist" (Austrian Robotics Workshop 2014), as used by
the ``opw_kinematics`` library: seven lengths ``a1, a2, b, c1, c2, c3, c4`` plus per-joint
``offsets`` and ``sign_corrections`` relating the paper's joint angles ``theta`` to the
robot's ``q``::

    theta = sign_corrections * q - offsets        q = (theta + offsets) * sign_corrections

Canonical frames (the paper's): A1 is the base z axis; at ``theta = 0`` the arm points up,
A2 and A3 are parallel to y, A4 and A6 are along z and A5 along y; the end frame is the
wrist centre moved by ``c4`` along A6, with the base frame's orientation at ``theta = 0``.

Inverse, derived here (the paper's Section 4 carries typos), all poses and branches at once:

1. wrist centre ``C = p - c4 R e_z``; ``m = sqrt(Cx^2 + Cy^2 - b^2)``;
2. shoulder ``front``/``back``: ``cx1 = +m`` / ``-m``, ``theta1 = atan2(Cy, Cx) - atan2(b, cx1)``;
3. elbow: in the arm plane the wrist is at ``(nx, nz) = (cx1 - a1, Cz - c1)``; with
   ``k = hypot(a2, c3)``, ``psi3 = atan2(a2, c3)`` and
   ``cos(beta) = (nx^2 + nz^2 - c2^2 - k^2) / (2 c2 k)``, ``beta = +-acos(.)``:
   ``theta3 = beta - psi3``, ``theta2 = atan2(nx, nz) - atan2(k sin beta, c2 + k cos beta)``;
4. wrist: ``M = (Rz(theta1) Ry(theta2 + theta3))^T R = Rz(theta4) Ry(theta5) Rz(theta6)``;
   ``theta5 = atan2(hypot(M02, M12), M22)``, ``theta4 = atan2(M12, M02)`` and ``theta6`` from
   the well-conditioned sum ``theta4 + theta6 = atan2(M10 - M01, M00 + M11)`` (or difference
   when ``cos theta5 < 0``), so that accuracy holds near ``theta5 = 0``; the flipped wrist is
   ``(theta4 + pi, -theta5, theta6 + pi)``.

Branch order (fixed): index ``4 * shoulder + 2 * elbow + wrist`` with shoulder 0 = ``cx1 > 0``,
elbow 0 = ``beta >= 0``, wrist 0 = ``theta5 >= 0``. A missing branch is NaN. Singular cases:
wrist centre on the A1 axis (``theta1`` free: the caller's value is used), ``theta5 = 0``
(only ``theta4 + theta6`` matters: the caller's ``theta4`` is kept), stretched/folded elbow
(``|sin beta|`` under ``TOL.double_root``, 1e-7: the double root that rounding in the target
splits by up to ~1e-8; both elbow slots equal). Farther from the stretched arm the two elbow
roots ``+-beta`` are kept (a pose made at A3 = phi + 1e-6 gives both phi +- 1e-6). Angles are returned wrapped to (-pi, pi] in the robot's convention.

Derivation of the parameters from a model (:func:`derive`, the family interface of
:mod:`.family`): on the zero-pose geometry, 1. A2 perpendicular to A1; 2. A3 parallel to A2;
3. A4 perpendicular to A3; 4. A5 perpendicular to A4; 5. A6 perpendicular to A5; 6. A4 and
A5 intersect (the wrist centre); 7. A6 passes through the wrist centre, each to ``tol``;
then the geometry is snapped onto them exactly (axes projected in that order, the wrist
axes moved through the wrist centre) and the parameters read off it. The canonical base
frame has z along A1 (pointed like the base z axis), its origin where A1 passes nearest
the base origin and x towards the A2 axis, so ``a1 >= 0``. Check 8 (the model reproduces
the robot's FK) is :mod:`.detect`'s, for every family.
"""

from __future__ import annotations

import math

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import KinematicsError
from ...joints import wrap
from ...tolerances import TOL
from .family import FamilyType, ZeroGeometry, closest_points

__all__ = ["OPWParameters", "forward", "inverse", "reach_margin", "derive", "FAMILY"]


@dataclass(frozen=True)
class OPWParameters:
    """Geometry of an OPW arm [m] and its joint convention relative to the paper's."""

    a1: float
    a2: float
    b: float
    c1: float
    c2: float
    c3: float
    c4: float
    offsets: tuple[float, ...] = (0.0,) * 6  # [rad]
    sign_corrections: tuple[int, ...] = (1,) * 6

    def __post_init__(self) -> None:
        object.__setattr__(self, "offsets", tuple(float(x) for x in self.offsets))
        object.__setattr__(self, "sign_corrections", tuple(int(s) for s in self.sign_corrections))
        if len(self.offsets) != 6 or len(self.sign_corrections) != 6 or any(s not in (-1, 1) for s in self.sign_corrections):
            raise ValueError(f"need 6 offsets and 6 sign corrections of +-1, got {self.offsets}, {self.sign_corrections}")

    def as_dict(self) -> dict[str, Any]:
        """The parameters by name (tuples as lists), for printing (``kr16kin info``)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


def _rot(theta1: NDArray, phi: NDArray) -> tuple[NDArray, ...]:
    return np.cos(theta1), np.sin(theta1), np.cos(phi), np.sin(phi)


def forward(p: OPWParameters, q: ArrayLike) -> NDArray[np.float64]:
    """End-frame poses in the canonical base frame, ``(N, 4, 4)`` for ``q`` of shape ``(N, 6)`` (or ``(6,)``)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    t = q * np.asarray(p.sign_corrections) - np.asarray(p.offsets)
    k, psi3 = np.hypot(p.a2, p.c3), np.arctan2(p.a2, p.c3)
    cx1 = p.c2 * np.sin(t[:, 1]) + k * np.sin(t[:, 1] + t[:, 2] + psi3) + p.a1
    cz1 = p.c2 * np.cos(t[:, 1]) + k * np.cos(t[:, 1] + t[:, 2] + psi3)
    c1, s1, cp, sp = _rot(t[:, 0], t[:, 1] + t[:, 2])
    Rc = np.empty((len(q), 3, 3))
    Rc[:, 0] = np.stack([c1 * cp, -s1, c1 * sp], -1)
    Rc[:, 1] = np.stack([s1 * cp, c1, s1 * sp], -1)
    Rc[:, 2] = np.stack([-sp, np.zeros_like(sp), cp], -1)
    c4, s4, c5, s5, c6, s6 = (f(t[:, i]) for i in (3, 4, 5) for f in (np.cos, np.sin))
    Re = np.empty((len(q), 3, 3))
    Re[:, 0] = np.stack([c4 * c5 * c6 - s4 * s6, -c4 * c5 * s6 - s4 * c6, c4 * s5], -1)
    Re[:, 1] = np.stack([s4 * c5 * c6 + c4 * s6, -s4 * c5 * s6 + c4 * c6, s4 * s5], -1)
    Re[:, 2] = np.stack([-s5 * c6, s5 * s6, c5], -1)
    T = np.zeros((len(q), 4, 4))
    T[:, :3, :3] = Rc @ Re
    T[:, 0, 3] = cx1 * c1 - p.b * s1
    T[:, 1, 3] = cx1 * s1 + p.b * c1
    T[:, 2, 3] = cz1 + p.c1
    T[:, :3, 3] += p.c4 * T[:, :3, 2]
    T[:, 3, 3] = 1.0
    return T


def reach_margin(p: OPWParameters, T: ArrayLike) -> NDArray[np.float64]:
    """How far [m] the wrist centre lies outside the reachable set, ``(N, 2, 2)``.

    Axis 1 is the shoulder branch (front, back); axis 2 holds (distance beyond the outer reach,
    distance inside the inner limit), each <= 0 when that side is satisfied. The inner limit
    includes the cylinder of radius ``|b|`` around A1 that the wrist centre cannot enter.
    """
    T = np.asarray(T, dtype=float).reshape(-1, 4, 4)
    C = T[:, :3, 3] - p.c4 * T[:, :3, 2]
    rho = np.hypot(C[:, 0], C[:, 1])
    m = np.sqrt(np.maximum(rho**2 - p.b**2, 0.0))
    k = np.hypot(p.a2, p.c3)
    nx = np.stack([m, -m], 1) - p.a1
    s = np.hypot(nx, (C[:, 2] - p.c1)[:, None])
    inner = np.maximum(abs(p.c2 - k) - s, (abs(p.b) - rho)[:, None])
    return np.stack([s - (p.c2 + k), inner], -1)


def inverse(
    p: OPWParameters,
    T: ArrayLike,
    *,
    q1_free: ArrayLike | float = 0.0,
    qw_free: ArrayLike | float = 0.0,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """All 8 geometric branches for end-frame poses ``T`` (``(N, 4, 4)``, canonical base frame).

    Args:
        p: the arm's parameters.
        T: ``(N, 4, 4)`` (or ``(4, 4)``) end-frame poses.
        q1_free: robot-convention A1 value [rad] used where the wrist centre is on the A1 axis
            (scalar or ``(N,)``).
        qw_free: robot-convention A4 value [rad] kept where A5 is singular (scalar or ``(N,)``).

    Returns:
        ``(Q, singular)``: ``Q`` of shape ``(N, 8, 6)`` in the robot's joint convention, wrapped
        to (-pi, pi], NaN rows for missing branches; ``singular`` ``(N, 8)`` bool, True within
        ``TOL.singular`` of a wrist, shoulder or elbow singularity.
    """
    T = np.asarray(T, dtype=float).reshape(-1, 4, 4)
    N = len(T)
    sg, off = np.asarray(p.sign_corrections, dtype=float), np.asarray(p.offsets)
    R = T[:, :3, :3]
    C = T[:, :3, 3] - p.c4 * R[:, :, 2]  # wrist centre
    # --- shoulder: (N, 2)
    rho = np.hypot(C[:, 0], C[:, 1])
    m2 = rho**2 - p.b**2
    m2 = np.where((m2 < 0) & (m2 >= -2 * abs(p.b) * TOL.reach), 0.0, m2)  # rounding at rho = |b|: reachable
    m = np.sqrt(np.maximum(m2, 0.0))
    base = np.arctan2(C[:, 1], C[:, 0])
    on_axis = rho < TOL.exact
    if on_axis.any():
        base = np.where(on_axis, np.broadcast_to(np.asarray(q1_free, float) * sg[0] - off[0], (N,)), base)
    cx1 = np.stack([m, -m], 1)
    th1 = base[:, None] - np.arctan2(p.b, cx1)
    # --- elbow: (N, 2, 2)
    k, psi3 = np.hypot(p.a2, p.c3), np.arctan2(p.a2, p.c3)
    nx = cx1 - p.a1
    nz = (C[:, 2] - p.c1)[:, None]
    D = (nx**2 + nz**2 - p.c2**2 - k**2) / (2 * p.c2 * k)
    ok = (np.abs(D) <= 1 + TOL.reach) & (m2 >= 0)[:, None]
    D = np.clip(D, -1.0, 1.0)
    D = np.where(np.sqrt((1.0 - D) * (1.0 + D)) < TOL.double_root, np.sign(D), D)  # a double root: one solution
    beta = np.arccos(D)[:, :, None] * np.array([1.0, -1.0])  # equal when |D| = 1: both slots hold it
    sb, cb = np.sin(beta), np.cos(beta)
    th3 = beta - psi3
    th2 = np.arctan2(nx, nz)[:, :, None] - np.arctan2(k * sb, p.c2 + k * cb)
    # --- wrist: M = Rc^T R, Rc = Rz(th1) Ry(phi)
    phi = th2 + th3
    c1, s1 = np.cos(th1)[:, :, None], np.sin(th1)[:, :, None]
    cp, sp = np.cos(phi), np.sin(phi)
    r0, r1, r2 = (R[:, i, None, None, :] for i in range(3))  # rows of R, (N, 1, 1, 3)
    u = c1[..., None] * r0 + s1[..., None] * r1  # (N, 2, 2, 3)
    v = -s1[..., None] * r0 + c1[..., None] * r1
    M0 = cp[..., None] * u - sp[..., None] * r2  # row 0 of M
    M2 = sp[..., None] * u + cp[..., None] * r2  # row 2 of M
    M1 = v
    s5 = np.hypot(M0[..., 2], M1[..., 2])
    th5 = np.arctan2(s5, M2[..., 2])
    th4 = np.arctan2(M1[..., 2], M0[..., 2])
    wsing = s5 < TOL.exact
    if wsing.any():
        free4 = np.broadcast_to(np.asarray(qw_free, float) * sg[3] - off[3], (N,))[:, None, None]
        th4 = np.where(wsing, free4, th4)
        th5 = np.where(wsing, np.where(M2[..., 2] >= 0, 0.0, np.pi), th5)
    sum46 = np.arctan2(M1[..., 0] - M0[..., 1], M0[..., 0] + M1[..., 1])
    dif46 = np.arctan2(-(M1[..., 0] + M0[..., 1]), -(M0[..., 0] - M1[..., 1]))
    th6 = np.where(M2[..., 2] >= 0, sum46 - th4, th4 - dif46)
    # --- assemble (N, 2, 2, 2, 6): shoulder, elbow, wrist
    th = np.empty((N, 2, 2, 2, 6))
    th[..., 0] = th1[:, :, None, None]
    th[..., 1] = th2[..., None]
    th[..., 2] = th3[..., None]
    flip = np.array([0.0, 1.0])
    th[..., 3] = th4[..., None] + np.pi * flip
    th[..., 4] = th5[..., None] * (1 - 2 * flip)
    th[..., 5] = th6[..., None] + np.pi * flip
    if wsing.any():  # one family: both wrist slots hold the same representative
        th[..., 1, 3:] = np.where(wsing[..., None], th[..., 0, 3:], th[..., 1, 3:])
    Q = wrap((th + off) * sg).reshape(N, 8, 6)
    Q[~np.repeat(ok, 4, axis=1)] = np.nan
    sing = (np.abs(np.sin(th5)) < TOL.singular)[..., None] | (np.abs(sb) < TOL.singular)[..., None] \
        | (np.sqrt(np.maximum(m2, 0)) < TOL.singular)[:, None, None, None]
    sing = np.broadcast_to(sing, (N, 2, 2, 2)).reshape(N, 8) & ~np.isnan(Q[..., 0])
    return Q, sing


def reach_message(p: OPWParameters, T: NDArray[np.float64]) -> str:
    """Why the end-frame pose ``T`` (4x4, family frame) has no solution, with the distance."""
    # reach_margin of one pose in floats (this is the message of every unreachable pose: numpy's
    # per-call overhead on (1, 2, 2) arrays was most of an unreachable solve)
    (_, _, zx, x), (_, _, zy, y), (_, _, zz, z) = T.reshape(4, 4)[:3].tolist()
    a1, b, c1, c2, c4, k = p.a1, p.b, p.c1, p.c2, p.c4, math.hypot(p.a2, p.c3)
    rho = math.hypot(x - c4 * zx, y - c4 * zy)
    m = math.sqrt(max(rho * rho - b * b, 0.0))
    s_front, s_back = math.hypot(m - a1, z - c4 * zz - c1), math.hypot(-m - a1, z - c4 * zz - c1)
    o1, i1 = s_front - (c2 + k), max(abs(c2 - k) - s_front, abs(b) - rho)
    o2, i2 = s_back - (c2 + k), max(abs(c2 - k) - s_back, abs(b) - rho)
    out, inner = (o1, i1) if max(o1, i1) <= max(o2, i2) else (o2, i2)  # the branch nearer to reachable
    if out > 0:
        return f"out of reach: the wrist centre is {out:.6g} m beyond the arm's reach"
    if inner > 0:
        return f"out of reach: the wrist centre is {inner:.6g} m inside the arm's inner limit"
    return "out of reach: no geometric solution exists for this pose"


# ----------------------------------------------------------------------------- derivation from a model


def _ry(t: float) -> NDArray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(t: float) -> NDArray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _unit(v: NDArray) -> NDArray:
    return v / np.linalg.norm(v)


def _checked(g: ZeroGeometry, tol: float) -> tuple[NDArray, NDArray, NDArray]:
    """Checks 1-7 on ``g`` to ``tol``; the geometry snapped onto them: ``(points, axes, wrist centre)``.

    Raises:
        KinematicsError: a check fails (the message names it and the measured value).
    """
    P, Z = g.points.copy(), g.axes / np.linalg.norm(g.axes, axis=1, keepdims=True)

    def need(value: float, what: str) -> None:
        if not value <= tol:
            raise KinematicsError(f"OPW check failed: {what} (measured {value:.3g}, tolerance {tol:g})")

    need(abs(Z[0] @ Z[1]), "A2 perpendicular to A1: |cos(A1, A2)|")
    need(float(np.linalg.norm(np.cross(Z[1], Z[2]))), "A3 parallel to A2: |sin(A2, A3)|")
    need(abs(Z[2] @ Z[3]), "A4 perpendicular to A3: |cos(A3, A4)|")
    need(abs(Z[3] @ Z[4]), "A5 perpendicular to A4: |cos(A4, A5)|")
    need(abs(Z[4] @ Z[5]), "A6 perpendicular to A5: |cos(A5, A6)|")
    a, b, d45 = closest_points(P[3], Z[3], P[4], Z[4])
    need(d45, "A4 and A5 intersect: distance between the axes [m]")
    Cw = 0.5 * (a + b)
    w6 = Cw - P[5]
    need(float(np.linalg.norm(w6 - Z[5] * (Z[5] @ w6))),
         "A6 passes through the A4/A5 intersection (wrist centre): distance [m]")
    # snap, in the order of the checks (each axis projected off the one it must be perpendicular to)
    Z[1] = _unit(Z[1] - (Z[1] @ Z[0]) * Z[0])
    Z[2] = np.sign(Z[2] @ Z[1]) * Z[1]
    Z[3] = _unit(Z[3] - (Z[3] @ Z[1]) * Z[1])
    Z[4] = _unit(Z[4] - (Z[4] @ Z[3]) * Z[3])
    Z[5] = _unit(Z[5] - (Z[5] @ Z[4]) * Z[4])
    P[3] = P[4] = P[5] = Cw
    return P, Z, Cw


def derive(g: ZeroGeometry, tol: float) -> tuple[OPWParameters, NDArray, NDArray]:
    """The exact OPW model nearest ``g``: ``(params, T_base_family, T_family_tip)`` (module docstring).

    Raises:
        KinematicsError: a structural check fails beyond ``tol`` [rad, m].
    """
    P, Z, Cw = _checked(g, tol)
    tiny = 1e-12  # below this a direction is undefined (a1 = 0, A1 horizontal) and a choice is made
    ez = Z[0] * (1.0 if Z[0][2] >= 0 else -1.0) if abs(Z[0][2]) > tiny else Z[0]
    o = P[0] - ez * (ez @ P[0])  # foot of the base origin on A1
    h = P[1] - o
    c1 = float(h @ ez)
    h = h - c1 * ez
    h = h - Z[1] * (Z[1] @ h)
    a1 = float(np.linalg.norm(h))
    ex = h / a1 if a1 > tiny else _unit(np.cross(Z[1], ez))
    ey = np.cross(ez, ex)
    B = np.eye(4)
    B[:3, :3], B[:3, 3] = np.column_stack([ex, ey, ez]), o
    Rinv = B[:3, :3].T
    pts = (P - o) @ Rinv.T
    ax = Z @ Rinv.T
    C = (Cw - o) @ Rinv.T
    sgn = lambda x: 1 if x >= 0 else -1  # noqa: E731
    s = [sgn(Z[0] @ ez), sgn(ax[1][1]), sgn(ax[2][1]), 0, 0, 0]
    v = pts[2] - pts[1]
    th2 = float(np.arctan2(v[0], v[2]))
    c2 = float(np.hypot(v[0], v[2]))
    w = C - pts[2]
    w[1] = 0.0
    s[3] = sgn(w @ ax[3]) if abs(w @ ax[3]) > tiny else 1
    u4 = s[3] * ax[3]
    phi = float(np.arctan2(u4[0], u4[2]))
    xloc = np.array([np.cos(phi), 0.0, -np.sin(phi)])
    a2, c3 = float(w @ xloc), float(w @ u4)
    z5 = _ry(phi).T @ ax[4]
    s[4] = sgn(z5[1])
    th4 = float(np.arctan2(-s[4] * z5[0], s[4] * z5[1]))
    z6 = (_ry(phi) @ _rz(th4)).T @ ax[5]
    s[5] = sgn(z6[2])
    th5 = float(np.arctan2(s[5] * z6[0], s[5] * z6[2]))
    u6 = s[5] * ax[5]
    c4 = float(((np.linalg.inv(B) @ g.tip)[:3, 3] - C) @ u6)
    offsets = tuple(0.0 if abs(x) < 1e-13 else float(x) for x in (0.0, -th2, th2 - phi, -th4, -th5, 0.0))
    params = OPWParameters(a1, a2, float(C[1]), c1, c2, c3, c4, offsets, tuple(s))
    E = np.linalg.inv(forward(params, np.zeros(6))[0]) @ np.linalg.inv(B) @ g.tip
    # Snap round-off so that exact geometries keep exact (identity) frames.
    B[np.abs(B) < 1e-14] = 0.0
    E[np.abs(E) < 1e-14] = 0.0
    E[np.abs(E - 1) < 1e-14] = 1.0
    return params, B, E


def kernel_fields(p: OPWParameters) -> dict[str, Any]:
    """The OPW kernel's constants (:data:`kr16kin.ik.closed_form.opw_kernel.LAYOUT`)."""
    k = float(np.hypot(p.a2, p.c3))  # > 0 and c2 > 0 on any arm with an elbow
    elbow = [k, float(np.arctan2(p.a2, p.c3)), p.c3 / k if k else 1.0, p.a2 / k if k else 0.0,
             1.0 / (2.0 * p.c2 * k) if k and p.c2 else 0.0]
    return {"opw": [p.a1, p.a2, p.b, p.c1, p.c2, p.c3, p.c4], "offsets": p.offsets, "signs": p.sign_corrections,
            "elbow": elbow}



#: The OPW family (the interface of :mod:`.family`).
FAMILY = FamilyType("opw", "opw (ortho-parallel base, spherical wrist)", 3, derive, forward, inverse, reach_message,
                    kernel_fields, "opw_kernel")
