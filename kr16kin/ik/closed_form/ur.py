"""Closed-form inverse kinematics of the UR family: three parallel axes, offset wrist.

Applies to 6R arms whose axes 2, 3 and 4 are parallel, axis 1 perpendicular to them,
axis 5 perpendicular to axis 4, and axis 6 perpendicular to axis 5 and meeting it
(Universal Robots UR3/UR5/UR10 and their clones). The OPW family (KR 16-2, ABB, ...)
is handled by :mod:`kr16kin.ik.closed_form.opw`; :mod:`kr16kin.ik.closed_form.detect` picks the right one.

Derivation (after Hawkins, "Analytic inverse kinematics for the Universal Robots UR-5/UR-10
arms", 2013, rewritten in product-of-exponentials form so that no DH table is needed):
every quantity is taken from the robot at q = 0, in its base frame: axis directions
``h_i`` and points ``p_i``, the common direction ``n = h2`` of axes 2-4, the tip pose ``M``,
and the wrist point ``W0`` where axes 5 and 6 meet. Joint zeros and directions are the
URDF's (no offsets; axes 3 and 4 may point against ``n``: sign ``sigma_i``).

1. ``W`` (the point ``W0`` carried by the tip) is moved by joints 1-4 only, and joints 2-4
   keep its component along ``n``: ``(R1 n) . (W - p1) = n . (W0 - p1)``, so
   ``q1 = phi +- acos(delta / r)`` (shoulder: 2 branches).
2. Axis 6 direction: ``(R1 n) . h6_target = n . R5(q5) h6`` gives ``q5`` (wrist: 2 branches).
3. ``Q = R1^T R_target M_R^T = Rn(psi) R5(q5) R6(q6)``: ``Q^T n = R6^T R5^T n`` gives ``q6``
   (Paden-Kahan subproblem 1), then ``psi = q2 + sigma3 q3 + sigma4 q4`` from ``Q``.
4. A point ``V0`` on axis 4 is moved by joints 1-3 only; ``V = W + R1 Rn(psi) (V0 - W0)``,
   and joints 2, 3 place it by a planar 2R problem (elbow: 2 branches); ``q4`` closes ``psi``.

Branch ``k`` of the ``(N, 8, 6)`` output is ``4 * shoulder + 2 * elbow + wrist`` (each bit
the ``-`` root of its step); NaN marks a branch that does not exist. Angles are wrapped to
(-pi, pi]; windings and joint limits are the analytic layer's business
(:mod:`kr16kin.ik.closed_form.solver`).

Windings: UR joints span +-2 pi (URDFs of example-robot-data: the elbow +-pi), so each
geometric branch has 2 in-limit windings per +-2 pi joint, 3 when that joint's value is
exactly 0 mod 2 pi: ``robot.ik`` returns up to 8 * 2^5 = 256 solutions at a generic pose
(8 * 3^5 at most). That product is the cap: no winding outside the limits is ever returned,
and ``robot.ik(T, limits=False)`` / ``robot.ik_batch`` give one per branch (8). Narrow the
URDF limits (or declare the joints ``continuous``: one turn, [-pi, pi]) to get fewer.

Derivation from a model (:func:`derive`, the family interface of :mod:`.family`): the
structure is checked on the zero-pose geometry to ``tol``, then snapped onto it exactly
(:meth:`URParameters.from_geometry`); the wrist point ``W0`` is where axes 5 and 6 meet,
wherever the URDF puts joint 6's origin on its axis (at the wrist point as in
example-robot-data's files, or at the flange as in ROS-Industrial's ``ur_description``).

Implementation: :func:`inverse` is the numpy reference of the steps above (all poses and
branches at once); :mod:`.ur_kernel` runs the same steps compiled, pose by pose in scalar
code; the tests check that both agree.

Singularities (flagged in :func:`inverse`'s second return): wrist (axis 6 parallel to axes
2-4, both ``q5`` roots meet: a one-parameter family of solutions, since axes 4 and 6 are
parallel but ``d5`` apart; the caller's ``q6_free`` is kept and joints 2-4 follow), shoulder
(both ``q1`` roots meet at ``r = |delta|``; or ``W`` on axis 1 when ``delta = 0``, ``q1`` free:
the caller's ``q1_free`` is used), elbow stretched or folded (both ``q3`` roots meet). Each
keeps one representative configuration that reproduces the pose; nothing divides by zero.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import KinematicsError
from ...joints import wrap
from ...poses import axis_angle_matrices
from ...tolerances import TOL
from .family import FamilyType, ZeroGeometry, closest_points

__all__ = ["URParameters", "forward", "inverse", "derive", "FAMILY"]


@dataclass(frozen=True, eq=False)
class URParameters:
    """Geometry of a UR-type arm in its base frame at q = 0 (derived by :func:`derive`).

    Attributes:
        axes: ``(6, 3)`` unit joint axes ``h_i`` (URDF directions) in the base frame.
        points: ``(6, 3)`` a point of each axis (the joint origin) in the base frame.
        tip_zero: ``(4, 4)`` pose ``M`` of the tip link in the base frame at q = 0 (the fixed
            base-to-canonical and tip-to-canonical transforms are folded into ``axes``,
            ``points`` and ``M``: the solver works in the robot's own frames).
        signs: ``(6,)`` joint sign corrections relative to the canonical directions
            (``h1``, ``n``, ``n``, ``n``, ``h5``, ``h6``): ``+-1``, only 3 and 4 can be -1.
        offsets: ``(6,)`` joint zero offsets [rad]: zeros, the URDF's zero is used as is.
        wrist_point: ``(3,)`` ``W0``, where axes 5 and 6 meet, in the base frame.
        d1, a2, a3, d4, d5, d6: the equivalents [m] of UR's DH table (magnitudes: UR lists
            ``a2``, ``a3`` negative): height of axis 2 above the base origin along axis 1,
            distance axis 2 - axis 3, axis 3 - axis 4, offset of axis 5 along the parallel
            axes from axis 1, axis 4 - wrist point along axis 5, wrist point - tip origin
            along axis 6.
    """

    axes: NDArray[np.float64]
    points: NDArray[np.float64]
    tip_zero: NDArray[np.float64]
    signs: NDArray[np.float64]
    offsets: NDArray[np.float64]
    wrist_point: NDArray[np.float64]
    d1: float
    a2: float
    a3: float
    d4: float
    d5: float
    d6: float

    @classmethod
    def from_geometry(cls, axes: ArrayLike, points: ArrayLike, tip_zero: ArrayLike, tol: float = TOL.geometry,
                      ) -> URParameters:
        """The exact UR model nearest the axes, axis points and tip pose at q = 0 (base frame).

        The structure is checked to ``tol`` [rad, m], then snapped onto it: axes 3 and 4 set
        parallel to axis 2 (``n``), axes 1 and 5 made perpendicular to ``n``, axis 6 to axis 5,
        and axis 6 moved onto its intersection with axis 5 (the wrist point ``W0``).

        Raises:
            KinematicsError: the geometry is not of the UR family beyond ``tol``; the message
                names the failed check and its measured value.
        """
        h = np.asarray(axes, dtype=float)
        h = h / np.linalg.norm(h, axis=1, keepdims=True)
        p = np.array(points, dtype=float)
        M = np.asarray(tip_zero, dtype=float)
        n = h[1]

        def angle(u: NDArray, v: NDArray) -> float:
            return float(np.arctan2(np.linalg.norm(np.cross(u, v)), u @ v))

        def fail(what: str, value: float, unit: str = "deg") -> None:
            shown = f"{np.degrees(value):.6g} deg" if unit == "deg" else f"{value:.6g} m"
            raise KinematicsError(f"not a UR-type arm: {what} (measured {shown}, tolerance {tol:g})")

        for i in (2, 3):
            a = angle(h[i], n)
            if not min(a, np.pi - a) <= tol:
                fail(f"axes 2, 3, 4 are not parallel: angle between axis 2 and axis {i + 1}", a)
        checks = ((0, 1, "axis 1 is not perpendicular to axes 2-4"), (3, 4, "axis 5 is not perpendicular to axis 4"),
                  (4, 5, "axis 6 is not perpendicular to axis 5"))
        for i, j, what in checks:
            a = angle(h[i], h[j])
            if not abs(a - np.pi / 2) <= tol:
                fail(f"{what}: angle between axes {i + 1} and {j + 1}", a)
        gap = closest_points(p[4], h[4], p[5], h[5])[2]
        if not gap <= tol:
            fail("axes 5 and 6 do not meet: distance between them", gap, "m")
        # snap onto the exact structure
        h[2], h[3] = np.sign(h[2] @ n) * n, np.sign(h[3] @ n) * n
        h[0] = _unit(h[0] - (h[0] @ n) * n)
        h[4] = _unit(h[4] - (h[4] @ n) * n)
        h[5] = _unit(h[5] - (h[5] @ h[4]) * h[4])
        W0, on6, _ = closest_points(p[4], h[4], p[5], h[5])  # the wrist point: where axes 5 and 6 meet
        p[5] = p[5] + (W0 - on6)
        V0 = p[3] + ((W0 - p[3]) @ n) * n  # foot of W0 on axis 4
        signs = np.array([1.0, 1.0, np.sign(h[2] @ n), np.sign(h[3] @ n), 1.0, 1.0])
        e1 = h[0]
        e2 = np.cross(n, e1)

        def planar(v: NDArray) -> NDArray:
            return np.array([v @ e1, v @ e2])

        a2 = float(np.linalg.norm(planar(p[2] - p[1])))
        a3 = float(np.linalg.norm(planar(V0 - p[2])))
        if a2 < DIST_MIN or a3 < DIST_MIN:
            fail("the parallel axes 2-4 do not form a 2R arm: distance axis 2 - axis 3 or axis 3 - axis 4",
                 min(a2, a3), "m")
        return cls(
            axes=h, points=p, tip_zero=M, signs=signs, offsets=np.zeros(6), wrist_point=W0,
            d1=float(abs(p[1] @ h[0])), a2=a2, a3=a3, d4=float(abs((W0 - p[0]) @ n)),
            d5=float(np.linalg.norm(W0 - V0)), d6=float(abs((M[:3, 3] - W0) @ h[5])),
        )

    def as_dict(self) -> dict[str, float | list[float]]:
        """The UR-DH equivalents and sign corrections, for printing (``kr16kin info``)."""
        return {"d1": self.d1, "a2": self.a2, "a3": self.a3, "d4": self.d4, "d5": self.d5, "d6": self.d6,
                "signs": self.signs.tolist(), "offsets": self.offsets.tolist()}


def _unit(v: NDArray) -> NDArray:
    return v / np.linalg.norm(v)


#: Below this distance [m] two parallel axes coincide (no 2R arm).
DIST_MIN = 1e-7


# ----------------------------------------------------------------------------- kinematics


def _rot(h: NDArray, c: NDArray, s: NDArray, x: NDArray) -> NDArray:
    """Rotate vectors ``x`` (``(..., 3)``) about the unit axis ``h`` by angles of cosine ``c``, sine ``s``."""
    c, s = np.asarray(c)[..., None], np.asarray(s)[..., None]
    return x * c + np.cross(h, x) * s + h * (x @ h)[..., None] * (1.0 - c)


def forward(params: URParameters, q: ArrayLike) -> NDArray[np.float64]:
    """Tip pose(s) of the (snapped) UR model in the base frame, by the product of exponentials:
    ``(6,)`` -> ``(4, 4)``, ``(N, 6)`` -> ``(N, 4, 4)``. Independent of Pinocchio."""
    a = np.asarray(q, dtype=float)
    Q = np.atleast_2d(a)
    R = np.broadcast_to(np.eye(3), (len(Q), 3, 3))
    t = np.zeros((len(Q), 3))
    for i in range(6):
        Ri = axis_angle_matrices(params.axes[i], Q[:, i])
        p = params.points[i]
        t = t + R @ p - np.einsum("nij,nj->ni", R, Ri @ p)
        R = R @ Ri
    M = params.tip_zero
    out = np.zeros((len(Q), 4, 4))
    out[:, :3, :3] = R @ M[:3, :3]
    out[:, :3, 3] = R @ M[:3, 3] + t
    out[:, 3, 3] = 1.0
    return out[0] if a.ndim == 1 else out


def inverse(params: URParameters, T: ArrayLike, *, q1_free: ArrayLike | float = 0.0,
            qw_free: ArrayLike | float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Every geometric branch for tip poses ``T`` (``(N, 4, 4)`` or ``(4, 4)``), base frame: the
    numpy reference of the steps in the module docstring (the compiled kernel is
    :func:`kr16kin.ik.closed_form.ur_kernel.raw`).

    Args:
        params: the arm's parameters (:func:`derive`).
        T: tip-link poses in the base frame (no tool).
        q1_free: A1 value [rad] used where the wrist point lies on axis 1 (only possible when
            ``d4 = 0``; scalar or ``(N,)``).
        qw_free: A6 value [rad] kept where the wrist is singular (axis 6 parallel to axes 2-4:
            a one-parameter family of solutions; scalar or ``(N,)``).

    Returns:
        ``(Q, singular)``: ``(N, 8, 6)`` joint values [rad] in the URDF's convention, wrapped to
        (-pi, pi], branch ``4 * shoulder + 2 * elbow + wrist``, NaN rows for branches out of
        reach; ``(N, 8)`` True where the sine of the shoulder, elbow or wrist double-root angle
        is under ``TOL.singular``.
    """
    T = np.asarray(T, dtype=float).reshape(-1, 4, 4)
    q6_free = qw_free
    N = len(T)
    h, pts, M = params.axes, params.points, params.tip_zero
    h1, n, h5, h6 = h[0], h[1], h[4], h[5]
    ey = np.cross(h1, n)
    e1, e2 = h1, -ey  # planar basis of rotations about n: Rn(+t) e1 = cos t e1 + sin t e2
    RM, tM = M[:3, :3], M[:3, 3]
    RT, pT = T[:, :3, :3], T[:, :3, 3]
    W0 = params.wrist_point

    # 1. shoulder: (R1 n) . (W - p1) = delta
    W = pT + RT @ (RM.T @ (W0 - tM))  # (N, 3)
    v = W - pts[0]
    vx, vy = v @ n, v @ ey
    r = np.hypot(vx, vy)
    delta = float(n @ (W0 - pts[0]))
    on_axis = r < TOL.exact
    ratio = np.where(on_axis, 0.0, delta / np.where(on_axis, 1.0, r))
    ok1 = np.abs(ratio) <= 1.0 + TOL.reach
    r1 = np.clip(ratio, -1.0, 1.0)
    ac1 = np.arccos(np.where((1.0 - r1) * (1.0 + r1) < TOL.double_root**2, np.sign(r1), r1))  # double root: one
    phi = np.where(on_axis, np.broadcast_to(np.asarray(q1_free, dtype=float), (N,)), np.arctan2(vy, vx))
    q1 = phi[:, None] + np.where(on_axis[:, None], 0.0, np.stack([ac1, -ac1], axis=1))  # (N, 2)
    c1, s1 = np.cos(q1), np.sin(q1)
    R1n = c1[..., None] * n + s1[..., None] * ey  # (N, 2, 3)

    # 2. wrist: n . R5(q5) h6 = (R1 n) . h6_target, i.e. A cos q5 + B sin q5 = c5 - C
    C = float((h5 @ h6) * (n @ h5))
    A, B = float(n @ h6) - C, float(n @ np.cross(h5, h6))
    h6t = RT @ (RM.T @ h6)  # (N, 3)
    c5 = np.einsum("nkj,nj->nk", R1n, h6t)
    # the sine from the cross product, not sqrt(1 - cos^2): accurate at the wrist singularity
    Rr2 = A**2 + B**2
    sin2 = np.sum(np.cross(R1n, h6t[:, None, :]) ** 2, axis=-1) - (1.0 - Rr2) + 2 * c5 * C - C**2
    x5 = (c5 - C) / np.sqrt(Rr2)
    ac5 = np.arctan2(np.sqrt(np.maximum(sin2, 0.0)), c5 - C)
    q5 = np.arctan2(B, A) + np.stack([ac5, -ac5], axis=-1)  # (N, 2 shoulder, 2 wrist)

    # 3. q6 from Q^T n = R6^T R5^T n, Q = R1^T R_T R_M^T; then psi = angle of Rn(psi) = Q R6^T R5^T
    y = np.einsum("ij,nkj->nki", RM, np.einsum("nji,nkj->nki", RT, R1n))[:, :, None, :]  # (N, 2, 1, 3)
    u = _rot(h5, np.cos(q5), -np.sin(q5), n)  # (N, 2, 2, 3)
    yp = y - (y @ h6)[..., None] * h6
    up = u - (u @ h6)[..., None] * h6
    sn, cs = np.cross(yp, up) @ h6, np.sum(yp * up, axis=-1)
    # both norms are |sin| of the wrist angle; below 1e-13 q6 is free to within 3e-13 rad of pose error
    wrist_sine = np.minimum(np.linalg.norm(yp, axis=-1), np.linalg.norm(up, axis=-1))
    wrist_sing = wrist_sine < TOL.ur_wrist_exact
    q6_keep = np.broadcast_to(np.asarray(q6_free, dtype=float), (N,))[:, None, None]
    q6 = np.where(wrist_sing, q6_keep, np.arctan2(sn, cs))
    R5h1 = _rot(h5, np.cos(q5), -np.sin(q5), h1)  # R5^T h1

    def psi_of(q6: NDArray) -> NDArray:
        x = _rot(h6, np.cos(q6), -np.sin(q6), R5h1)  # R6^T R5^T h1
        x = np.einsum("ji,nkwj->nkwi", RM, x)  # R_M^T x
        x = np.einsum("nij,nkwj->nkwi", RT, x)  # R_T R_M^T x
        x = _rot(h1, c1[:, :, None], -s1[:, :, None], x)  # R1^T R_T R_M^T x
        return np.arctan2(x @ e2, x @ e1)  # (N, 2, 2)

    # 4. elbow: planar 2R placing V (point of axis 4) with joints 2, 3
    A2, A3 = pts[1], pts[2]
    V0 = pts[3] + ((W0 - pts[3]) @ n) * n
    L1, L2 = params.a2, params.a3
    Wb = pts[0] + _rot(h1, c1, -s1, v[:, None, :])  # E1^-1 W, (N, 2, 3)
    cx, cy = (Wb - A2) @ e1, (Wb - A2) @ e2  # (N, 2)
    u = V0 - W0
    ux, uy = u @ e1, u @ e2

    def elbow_k(psi: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """Planar coordinates of V relative to axis 2 and the elbow cosine ``k``."""
        cp, sp = np.cos(psi), np.sin(psi)
        tx = cx[:, :, None] + cp * ux - sp * uy
        ty = cy[:, :, None] + sp * ux + cp * uy
        return tx, ty, (tx**2 + ty**2 - L1**2 - L2**2) / (2 * L1 * L2)

    psi = psi_of(q6)
    tx, ty, k = elbow_k(psi)
    # Wrist singular: q6 is free, and V moves on a circle of radius d5 about W as it turns.
    # Where the caller's q6 leaves V out of the elbow's reach, take the q6 putting V where
    # the elbow is nearest a right angle (|V - axis 2|^2 = a2^2 + a3^2).
    # Nearly singular (sine under TOL.ur_wrist_near): q6 is determined but ill-conditioned (error
    # ~ eps / sine), which can push V out of reach of a stretched or folded elbow (where
    # clipping the elbow cosine would cost pose accuracy); turn q6 by the least angle that
    # brings V back to the reach boundary, if that costs under 1e-12 of pose (angle x sine).
    fold = abs(L1 - L2) / (L1 + L2)  # folded, V is |L1 - L2| from axis 2: the slack on k shrinks with it

    def k_tol(k: NDArray) -> NDArray:
        return TOL.reach * np.where(k > 0, 1.0, fold)

    fix = wrist_sing & (np.abs(k) > 1.0 + k_tol(k))
    near = ~wrist_sing & (wrist_sine < TOL.ur_wrist_near) & (np.abs(k) > 1.0)  # any excess: clipping it costs pose
    if fix.any() or near.any():
        rc, ru = np.hypot(cx, cy)[:, :, None], float(np.hypot(ux, uy))
        D2 = np.where(near, np.where(k > 0, (L1 + L2) ** 2, (L1 - L2) ** 2), L1**2 + L2**2)
        cos_t = (D2 - rc**2 - ru**2) / np.maximum(2 * rc * ru, 1e-300)
        base = np.arctan2(cy, cx)[:, :, None] - np.arctan2(uy, ux)
        a = np.arccos(np.clip(cos_t, -1.0, 1.0))
        plus, minus = base + a, base - a
        nearer = np.abs(wrap(plus - psi)) <= np.abs(wrap(minus - psi))
        target = np.where(near & ~nearer, minus, plus)
        s_dir = np.sign(x5)[:, :, None]  # R5 h6 = s_dir n: turning q6 by t turns psi by -s_dir t
        dq6 = wrap(s_dir * (psi - target))
        apply = fix | (near & (np.abs(dq6) * wrist_sine < 1e-12))
        q6 = np.where(apply, q6 + dq6, q6)
        psi = psi_of(q6)
        tx, ty, k = elbow_k(psi)
    a, b = A3 - A2, V0 - A3
    al_a, al_b = np.arctan2(a @ e2, a @ e1), np.arctan2(b @ e2, b @ e1)
    ok3 = np.abs(k) <= 1.0 + k_tol(k)
    k3 = np.clip(k, -1.0, 1.0)
    ac3 = np.arccos(np.where((1.0 - k3) * (1.0 + k3) < TOL.double_root**2, np.sign(k3), k3))  # double root: one
    th3 = al_a - al_b + np.stack([ac3, -ac3], axis=2)  # (N, 2 s, 2 e, 2 w)
    gx = L1 * np.cos(al_a) + L2 * np.cos(al_b + th3)
    gy = L1 * np.sin(al_a) + L2 * np.sin(al_b + th3)
    th2 = np.arctan2(ty, tx)[:, :, None, :] - np.arctan2(gy, gx)
    th4 = psi[:, :, None, :] - th2 - th3

    shape = (N, 2, 2, 2)
    Q = np.stack([
        np.broadcast_to(q1[:, :, None, None], shape), th2, params.signs[2] * th3, params.signs[3] * th4,
        np.broadcast_to(q5[:, :, None, :], shape), np.broadcast_to(q6[:, :, None, :], shape),
    ], axis=-1)
    Q = wrap(Q)
    ok = ok1[:, None, None, None] & ok3[:, :, None, :]
    Q = np.where(ok[..., None], Q, np.nan).reshape(N, 8, 6)
    sines = np.minimum.reduce([
        np.broadcast_to(np.where(on_axis, 0.0, np.sin(ac1))[:, None, None, None], shape),
        np.broadcast_to(np.sin(ac3)[:, :, None, :], shape),
        np.broadcast_to(np.sin(ac5)[:, :, None, None], shape),
    ]).reshape(N, 8)
    return Q, (sines < TOL.singular) & ~np.isnan(Q[..., 0])


def reach_message(params: URParameters, T: NDArray[np.float64]) -> str:
    """Why the tip pose ``T`` has no solution (the UR inverse has no distance to report)."""
    return "out of reach: no geometric solution exists for this pose"


def derive(g: ZeroGeometry, tol: float) -> tuple[URParameters, NDArray, NDArray]:
    """The exact UR model nearest ``g`` (:meth:`URParameters.from_geometry`), in the robot's own
    frames (identity family frames).

    Raises:
        KinematicsError: a structural check fails beyond ``tol`` [rad, m].
    """
    return URParameters.from_geometry(g.axes, g.points, g.tip, tol), np.eye(4), np.eye(4)


def kernel_fields(params: URParameters) -> dict[str, Any]:
    """What the kernel derives from ``params`` before its pose loop
    (:data:`kr16kin.ik.closed_form.ur_kernel.LAYOUT`, names as in :func:`inverse`)."""
    h, pts, M, W0 = params.axes, params.points, params.tip_zero, params.wrist_point
    h1, n, h5, h6 = h[0], h[1], h[4], h[5]
    ey = np.cross(h1, n)
    e1, e2 = h1, -ey
    RM, tM = M[:3, :3], M[:3, 3]
    V0 = pts[3] + ((W0 - pts[3]) @ n) * n
    C = float((h5 @ h6) * (n @ h5))
    A, B = float(n @ h6) - C, float(n @ np.cross(h5, h6))
    ux, uy = float((V0 - W0) @ e1), float((V0 - W0) @ e2)
    a, b = pts[2] - pts[1], V0 - pts[2]
    al_a = float(np.arctan2(a @ e2, a @ e1))
    L1, L2 = params.a2, params.a3
    Bf = np.stack([e1, e2, n])
    return {"h1": h1, "n": n, "h5": h5, "h6": h6, "ey": ey, "p1": pts[0], "p2": pts[1],
            "w_tip": RM.T @ (W0 - tM), "h6_tip": RM.T @ h6, "RM": RM, "delta": float(n @ (W0 - pts[0])), "C": C,
            "R2": A**2 + B**2, "ux": ux, "uy": uy, "al_a": al_a, "al_b": float(np.arctan2(b @ e2, b @ e1)),
            "L1": L1, "L2": L2, "sg3": params.signs[2], "sg4": params.signs[3],
            # constants of the pose loop, derived once per robot
            "phi5": float(np.arctan2(B, A)), "sqR": float(np.hypot(A, B)), "ru": float(np.hypot(ux, uy)),
            "aux": float(np.arctan2(uy, ux)), "LL": L1**2 + L2**2, "fold": abs(L1 - L2) / (L1 + L2),
            "g_a": L1 * np.array([np.cos(al_a), np.sin(al_a)]),
            "cs5": np.array([A, B]) / np.hypot(A, B),
            # the model's forward kinematics (the batch residual), in the frame Bf = (e1, e2, n) of the
            # parallel axes: W0 = p1 + d12 + d23 + d34 + d4w at q = 0, the tip origin W0 + tip_w
            "B": Bf, "BRM": Bf @ RM, "h5_b": Bf @ h5, "h6_b": Bf @ h6, "d12_b": Bf @ (pts[1] - pts[0]),
            "d23": Bf @ a, "d34": Bf @ b, "d4w_b": Bf @ (W0 - V0), "tip_w_b": Bf @ (tM - W0)}



#: The UR family (the interface of :mod:`.family`).
FAMILY = FamilyType("ur", "ur (axes 2-4 parallel, offset wrist)", 5, derive, forward, inverse, reach_message,
                    kernel_fields, "ur_kernel")
