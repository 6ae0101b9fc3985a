"""Poses in SE(3): construction, validation, KUKA XYZABC, distances.

Conventions (see also the README):

* A pose is a 4x4 homogeneous ``numpy`` array ``T`` mapping child to parent
  coordinates (``p_parent = T[:3, :3] @ p_child + T[:3, 3]``); a batch is ``(N, 4, 4)``.
  A :class:`pinocchio.SE3` is accepted wherever a pose is.
* SI units and radians everywhere except the KUKA helpers, which take and give
  millimetres and degrees (their names end in ``_kuka``).
* ``rpy`` is URDF's roll-pitch-yaw: ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
* Quaternions are scalar-last ``(x, y, z, w)``, as in Pinocchio and SciPy.
* KUKA ``A, B, C`` are intrinsic Z-Y'-X'' angles: ``R = Rz(A) @ Ry(B) @ Rx(C)``, which
  is the same matrix as URDF's ``rpy = (C, B, A)``.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError, short_repr
from .jit import entry_point, njit
from .parallel import MIN_ROWS_PER_THREAD, run_rows

__all__ = [
    "pose",
    "as_pose",
    "as_poses",
    "from_kuka",
    "to_kuka",
    "position_distance",
    "orientation_distance",
    "pose_distance",
    "rotation_angle",
    "axis_angle_matrices",
    "ORTHONORMAL_TOL",
    "PROJECTION_TOL",
    "project_rotations",
]

#: How far ``R.T @ R`` may be from the identity (Frobenius norm) for a rotation to be accepted:
#: any rotation written with 6 decimals and read back is (rounding moves it by up to 3e-6).
ORTHONORMAL_TOL = 1e-5
#: Accepted rotations farther than this from orthonormal are projected onto SO(3) (a pose read
#: back from text with 6 decimals is ~1e-6 off; one made by multiplying rotations is ~1e-16 off).
PROJECTION_TOL = 1e-14


def _numbers(x: Any, what: str, order: Literal["C", "K"] = "K") -> NDArray[np.float64]:
    """``x`` as a float array, or an :class:`InputError` naming it (text, dicts, ragged lists)."""
    try:
        return np.array(x, dtype=float, order=order)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a 4x4 matrix or pinocchio.SE3 of numbers, got {short_repr(x)}") from None


def _zyx_matrices(z: ArrayLike, y: ArrayLike, x: ArrayLike) -> NDArray[np.float64]:
    """``Rz(z) @ Ry(y) @ Rx(x)`` [rad], ``(..., 3, 3)`` over the broadcast angle arrays (URDF's rpy
    ``(x, y, z)``, KUKA's ``A, B, C = z, y, x``)."""
    sz, cz = np.sin(z), np.cos(z)
    sy, cy = np.sin(y), np.cos(y)
    sx, cx = np.sin(x), np.cos(x)
    return np.stack([np.stack([cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx], -1),
                     np.stack([sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx], -1),
                     np.stack([-sy, cy * sx, cy * cx], -1)], -2)


def _quat_matrix(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """The rotation of the unit quaternion ``q`` ``(x, y, z, w)``."""
    x, y, z, w = q
    return np.array([[1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
                     [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
                     [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)]])


def _finite(a: NDArray, what: str) -> NDArray:
    bad = ~np.isfinite(a)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        where = f" (pose {idx[0]})" if a.ndim == 3 else ""
        element = f" element [{', '.join(map(str, idx[-2:] if a.ndim == 3 else idx))}]" if idx else ""
        raise InputError(f"{what}{where}:{element} is {a[idx]}; expected finite numbers "
                         f"({int(bad.sum())} NaN or inf in all)")
    return a


def pose(
    xyz: ArrayLike,
    rpy: ArrayLike | None = None,
    quat: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Build a 4x4 pose from a position and an orientation.

    Args:
        xyz: position [m], shape ``(3,)``.
        rpy: URDF roll, pitch, yaw [rad] (``R = Rz(y) Ry(p) Rx(r)``).
        quat: unit quaternion ``(x, y, z, w)``. At most one of ``rpy``/``quat``; neither
            gives the identity rotation.

    Raises:
        InputError: wrong shapes, NaN/inf, both orientations given, or a zero quaternion.
    """
    p = _finite(np.asarray(xyz, dtype=float), "xyz")
    if p.shape != (3,):
        raise InputError(f"xyz must have shape (3,), got {p.shape}")
    if rpy is not None and quat is not None:
        raise InputError("give rpy or quat, not both")
    T = np.eye(4)
    T[:3, 3] = p
    if rpy is not None:
        a = _finite(np.asarray(rpy, dtype=float), "rpy")
        if a.shape != (3,):
            raise InputError(f"rpy must have shape (3,), got {a.shape}")
        T[:3, :3] = _zyx_matrices(a[2], a[1], a[0])  # extrinsic x-y-z = Rz Ry Rx
    elif quat is not None:
        qv = _finite(np.asarray(quat, dtype=float), "quat")
        if qv.shape != (4,):
            raise InputError(f"quat must have shape (4,) as (x, y, z, w), got {qv.shape}")
        n = np.linalg.norm(qv)
        if n < 1e-12:
            raise InputError(f"quat {qv} has zero norm")
        T[:3, :3] = _quat_matrix(qv / n)
    return T


def _check_rotations(T: NDArray, what: str) -> None:
    R = T[..., :3, :3]
    with np.errstate(over="ignore", invalid="ignore"):  # huge entries: inf or NaN, refused below
        err = np.linalg.norm(np.swapaxes(R, -1, -2) @ R - np.eye(3), axis=(-2, -1))
        det = np.linalg.det(R)
    bad = ~(err <= ORTHONORMAL_TOL) | ~(det > 0)  # NaN (overflowing entries) is bad too
    if np.any(bad):
        i = int(np.flatnonzero(bad.ravel())[0])
        e, d = float(np.ravel(err)[i]), float(np.ravel(det)[i])
        where = f" (pose {i})" if T.ndim == 3 else ""
        raise InputError(
            f"{what}{where}: rotation is not orthonormal (|R^T R - I| = {e:.3g}, det = {d:.6g}; "
            f"tolerance {ORTHONORMAL_TOL:g})"
        )
    bottom = T[..., 3, :]
    off = np.abs(bottom - np.array([0.0, 0.0, 0.0, 1.0])) > 1e-12
    if np.any(off):
        i = int(np.flatnonzero(off.any(axis=-1).ravel())[0])
        where = f" (pose {i})" if T.ndim == 3 else ""
        row = bottom.reshape(-1, 4)[i]
        raise InputError(f"{what}{where}: last row must be [0, 0, 0, 1], got [{', '.join(f'{v:g}' for v in row)}]")


def project_rotations(T: NDArray[np.float64]) -> NDArray[np.float64]:
    """``T`` (``(..., 4, 4)``, rotations accepted by the checks) with each rotation replaced, in
    place, by its polar factor (the nearest rotation in the Frobenius norm, by SVD) where it is
    more than :data:`PROJECTION_TOL` from orthonormal; returns ``T``."""
    R = T[..., :3, :3]
    err = np.linalg.norm(np.swapaxes(R, -1, -2) @ R - np.eye(3), axis=(-2, -1))
    far = err > PROJECTION_TOL
    if np.any(far):
        U, _, Vt = np.linalg.svd(R[far])
        R[far] = U @ Vt
    return T


@njit(cache=True)
def _pose_ok(T: NDArray[np.float64], project: bool = True) -> bool:  # pragma: no cover - compiled
    """True when the 4x4 ``T`` is certainly a valid pose: finite, ``|R^T R - I|_F <= ORTHONORMAL_TOL``,
    ``det R > 0``, last row exactly ``[0, 0, 0, 1]``; its rotation is then projected onto SO(3) in
    place when more than :data:`PROJECTION_TOL` from orthonormal (Newton-Schulz iteration
    ``R <- R (3 I - R^T R) / 2``, which converges quadratically to the polar factor: 1e-6 ->
    1e-12 -> rounding). False means "check with numpy" (which raises with the full message, or
    accepts a last row within 1e-12). With ``project`` False, ``T`` is only read: a pose that
    needs projecting gives False."""
    s = 0.0
    for r in range(4):
        for c in range(4):
            s += T[r, c]
    if not math.isfinite(s) or T[3, 0] != 0.0 or T[3, 1] != 0.0 or T[3, 2] != 0.0 or T[3, 3] != 1.0:
        return False
    err = 0.0
    for i in range(3):
        for j in range(i, 3):
            g = T[0, i] * T[0, j] + T[1, i] * T[1, j] + T[2, i] * T[2, j] - (1.0 if i == j else 0.0)
            err += g * g if i == j else 2.0 * g * g
    det = (T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1]) - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
           + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0]))
    if not (err <= ORTHONORMAL_TOL * ORTHONORMAL_TOL and det > 0.0):
        return False
    if err <= PROJECTION_TOL * PROJECTION_TOL:  # nothing to project (no scratch to allocate)
        return True
    if not project:
        return False
    G = np.empty((3, 3))
    R = np.empty((3, 3))
    for _ in range(6):
        if err <= PROJECTION_TOL * PROJECTION_TOL:
            break
        for i in range(3):
            for j in range(3):
                G[i, j] = -0.5 * (T[0, i] * T[0, j] + T[1, i] * T[1, j] + T[2, i] * T[2, j])
            G[i, i] += 1.5
        for r in range(3):
            for j in range(3):
                R[r, j] = T[r, 0] * G[0, j] + T[r, 1] * G[1, j] + T[r, 2] * G[2, j]
        err = 0.0
        for r in range(3):
            for j in range(3):
                T[r, j] = R[r, j]
        for i in range(3):
            for j in range(i, 3):
                g = T[0, i] * T[0, j] + T[1, i] * T[1, j] + T[2, i] * T[2, j] - (1.0 if i == j else 0.0)
                err += g * g if i == j else 2.0 * g * g
    return True


@njit(cache=True, nogil=True)
def _poses_ok(T: NDArray[np.float64], ok: NDArray[np.bool_]) -> None:  # pragma: no cover - compiled
    """:func:`_pose_ok` of each pose of ``T`` ``(N, 4, 4)`` into ``ok`` ``(N,)``: the same check (and
    projection, in place) as a single pose gets, row by row (run over threads by :func:`as_poses`)."""
    for n in range(T.shape[0]):
        ok[n] = _pose_ok(T[n], True)  # the flag given: an omitted default would be a second signature


@njit(cache=True, nogil=True)
def _poses_clean(T: NDArray[np.float64], ok: NDArray[np.bool_]) -> None:  # pragma: no cover - compiled
    """``ok[n]`` := pose ``n`` of ``T`` passes :func:`_pose_ok` with nothing to project (``T`` only read)."""
    for n in range(T.shape[0]):
        ok[n] = _pose_ok(T[n], False)


@njit(cache=True, nogil=True)
def _all_ok(T: NDArray[np.float64], project: bool) -> bool:  # pragma: no cover - compiled
    """Whether every pose of ``T`` ``(N, 4, 4)`` passes :func:`_pose_ok` (each projected in place with ``project``;
    without, ``T`` is only read and the first pose that fails ends the loop): a small batch's check in one call,
    without the flag array and its ``all()`` that :func:`_poses_ok` over threads needs."""
    ok = True
    for n in range(T.shape[0]):
        if not _pose_ok(T[n], project):
            ok = False
            if not project:
                break
    return ok


_F64 = np.dtype(np.float64)


def as_pose(target: Any, what: str = "pose") -> NDArray[np.float64]:
    """Return ``target`` as a validated 4x4 float array (always a copy).

    Accepts a 4x4 array-like or a :class:`pinocchio.SE3`. A rotation within
    :data:`ORTHONORMAL_TOL` of orthonormal is accepted and, when more than
    :data:`PROJECTION_TOL` off (a pose read back from text with 6 decimals), replaced by the
    nearest rotation (polar decomposition): the pose returned, and what solvers measure their
    residuals against, is that projection.

    Raises:
        InputError: not 4x4, NaN/inf, a non-orthonormal rotation or a bad last row.
    """
    # Fast path (a float64 4x4 array: what every single-pose IK call passes): one compiled
    # check instead of numpy reductions, whose fixed cost would dominate a single-pose IK call.
    # Any doubt falls through to the numpy checks, which raise with the full message.
    if type(target) is np.ndarray and target.dtype is _F64 and target.shape == (4, 4):
        T = target.copy()
    else:
        if hasattr(target, "homogeneous") and hasattr(target, "rotation"):  # pinocchio.SE3
            target = target.homogeneous
        T = _numbers(target, what, order="C")
        if T.shape != (4, 4):
            raise InputError(f"{what} must be a 4x4 matrix or pinocchio.SE3, got shape {T.shape}")
    if not _POSE_OK[0](T, True):
        _finite(T, what)
        _check_rotations(T, what)
        project_rotations(T)
    return T


def _first_pose_ok(T: NDArray[np.float64], project: bool) -> bool:
    """:func:`_pose_ok` of a C-contiguous float64 4x4 ``T``, which loads (or compiles) it and puts its
    compiled entry (:func:`kr16kin.jit.entry_point`: no type dispatch) in :data:`_POSE_OK` for the next calls."""
    _POSE_OK[0] = entry_point(_pose_ok, (np.eye(4), True))
    return _POSE_OK[0](T, project)


#: :func:`_pose_ok` as :func:`as_pose` calls it: on a C-contiguous float64 4x4 array (what as_pose makes), and a bool.
_POSE_OK: list[Callable[[NDArray[np.float64], bool], bool]] = [_first_pose_ok]


def _first_all_ok(T: NDArray[np.float64], project: bool) -> bool:
    """:func:`_all_ok` of an aligned C-contiguous float64 ``(N, 4, 4)`` ``T``, which puts its compiled entry in
    :data:`_ALL_OK` (as :func:`_first_pose_ok` does)."""
    _ALL_OK[0] = entry_point(_all_ok, (np.eye(4)[None], True))
    return _ALL_OK[0](T, project)


#: :func:`_all_ok` as :func:`as_poses` calls it on a batch of fewer than :data:`_SMALL` poses.
_ALL_OK: list[Callable[[NDArray[np.float64], bool], bool]] = [_first_all_ok]
#: Batches of fewer poses are checked on the calling thread in one call (:func:`run_rows` would not split them).
_SMALL = 2 * MIN_ROWS_PER_THREAD


def as_poses(targets: Any, what: str = "poses", *, copy: bool = True) -> NDArray[np.float64]:
    """Return ``targets`` as a validated ``(N, 4, 4)`` array (a single pose gives N = 1): each pose
    checked and projected exactly as :func:`as_pose` does.

    Args:
        targets: ``(N, 4, 4)`` or ``(4, 4)`` array-like, or a list of :class:`pinocchio.SE3`.
        what: the name used in error messages.
        copy: True: always a copy. False: ``targets`` itself when it is already a C-contiguous
            float64 ``(N, 4, 4)`` array that needs no projection (for callers that only read it:
            a batch of 1e5 poses is 13 MB not copied).

    Raises:
        InputError: not ``(N, 4, 4)``, or a pose :func:`as_pose` would refuse (the message names it).
    """
    if (not copy and type(targets) is np.ndarray and targets.dtype is _F64 and targets.ndim == 3
            and targets.shape[1:] == (4, 4) and targets.flags.c_contiguous):
        if targets.shape[0] < _SMALL and targets.flags.aligned:  # one compiled call: 0.5 us for 1 pose, 3 us for 200
            if _ALL_OK[0](targets, False):
                return targets
        else:
            clean = np.empty(targets.shape[0], np.bool_)
            run_rows(_poses_clean, targets.shape[0], (targets, clean), (0, 1))
            if clean.all():
                return targets
    if isinstance(targets, (list, tuple)) and targets and hasattr(targets[0], "homogeneous"):
        targets = [t.homogeneous for t in targets]
    T = _numbers(targets, what, order="C")
    if T.ndim == 2:
        T = T[None]
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise InputError(f"{what} must have shape (N, 4, 4), got {T.shape}")
    # the compiled check (and projection) of each pose, over threads for a large batch; any doubt:
    # numpy, with the full message
    if T.shape[0] < _SMALL:
        good = _ALL_OK[0](T, True)
    else:
        ok = np.empty(T.shape[0], np.bool_)
        run_rows(_poses_ok, T.shape[0], (T, ok), (0, 1))
        good = bool(ok.all())
    if not good:
        _finite(T, what)
        _check_rotations(T, what)
        project_rotations(T)
    return T


def from_kuka(
    x_mm: ArrayLike,
    y_mm: float | None = None,
    z_mm: float | None = None,
    a_deg: float | None = None,
    b_deg: float | None = None,
    c_deg: float | None = None,
) -> NDArray[np.float64]:
    """KUKA ``{X, Y, Z, A, B, C}`` (mm, deg; intrinsic Z-Y'-X'') to a 4x4 pose in metres.

    Takes six numbers, or one array of them as :func:`to_kuka` returns it: ``(6,)`` gives a
    ``(4, 4)`` pose, ``(N, 6)`` an ``(N, 4, 4)`` batch.

    Raises:
        InputError: not six values (or a ``(6,)`` / ``(N, 6)`` array), or NaN/inf.
    """
    rest = (y_mm, z_mm, a_deg, b_deg, c_deg)
    try:
        v = np.array(x_mm if all(r is None for r in rest) else [x_mm, *rest], dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"KUKA XYZABC must be numbers [mm, deg], got {x_mm!r}"
                         + ("" if all(r is None for r in rest) else f", {', '.join(map(repr, rest))}")) from None
    if all(r is None for r in rest):
        if not (v.shape == (6,) or (v.ndim == 2 and v.shape[1] == 6)):
            raise InputError(f"from_kuka takes X, Y, Z [mm], A, B, C [deg], or an array of shape (6,) or (N, 6); "
                             f"got shape {v.shape}")
    elif any(r is None for r in rest):
        raise InputError("from_kuka takes six values X, Y, Z [mm], A, B, C [deg], or one (6,) / (N, 6) array; "
                         f"got {sum(r is not None for r in rest) + 1} values")
    _finite(v, "KUKA XYZABC")
    V = np.atleast_2d(v)
    T = np.broadcast_to(np.eye(4), (len(V), 4, 4)).copy()
    T[:, :3, 3] = V[:, :3] / 1000.0
    if len(V):
        A = np.radians(V[:, 3:])
        T[:, :3, :3] = _zyx_matrices(A[:, 0], A[:, 1], A[:, 2])
    return T[0] if v.ndim == 1 else T


def to_kuka(T: Any) -> NDArray[np.float64]:
    """A 4x4 pose to KUKA ``[X, Y, Z, A, B, C]`` (mm, deg; A, C in (-180, 180], B in [-90, 90]).

    A batch ``(N, 4, 4)`` gives ``(N, 6)``. At B = +-90 deg (gimbal lock) A and C are not
    unique; C is then set to 0.
    """
    if isinstance(T, np.ndarray) and T.ndim == 3:
        return np.array([to_kuka(M) for M in as_poses(T)]).reshape(len(T), 6)
    M = as_pose(T)
    out = np.empty(6)
    out[:3] = M[:3, 3] * 1000.0
    R = M[:3, :3]
    # R = Rz(A) Ry(B) Rx(C): R[2,0] = -sin B, R[1,0]/R[0,0] = tan A, R[2,1]/R[2,2] = tan C
    sb = -R[2, 0]
    cb = np.hypot(R[0, 0], R[1, 0])
    b = np.arctan2(sb, cb)
    if cb < 1e-12:
        a, c = np.arctan2(-R[0, 1], R[1, 1]), 0.0
    else:
        a, c = np.arctan2(R[1, 0], R[0, 0]), np.arctan2(R[2, 1], R[2, 2])
    out[3:] = np.degrees([a, b, c])
    for k in (3, 5):  # arctan2(-0.0, x < 0) = -pi: A and C in (-180, 180] as documented
        if out[k] <= -180.0:
            out[k] += 360.0
    return out


def position_distance(T1: Any, T2: Any) -> NDArray[np.float64] | float:
    """Euclidean distance [m] between the origins of two poses (or batches, broadcast)."""
    A, B = _pair(T1, T2)
    d = np.linalg.norm(A[..., :3, 3] - B[..., :3, 3], axis=-1)
    return float(d) if d.ndim == 0 else d


def orientation_distance(T1: Any, T2: Any) -> NDArray[np.float64] | float:
    """Angle [rad] of the relative rotation ``R1^T R2``, in [0, pi] (or batches, broadcast)."""
    A, B = _pair(T1, T2)
    ang = rotation_angle(A[..., :3, :3], B[..., :3, :3])
    return float(ang) if ang.ndim == 0 else ang


def rotation_angle(R_a: ArrayLike, R_b: ArrayLike) -> NDArray[np.float64]:
    """Angle [rad] of ``R_a^T R_b`` in [0, pi], for rotations ``(..., 3, 3)`` (broadcast).

    The one rotation distance of the package (the rotational part of SE(3)'s log error).
    ``atan2(|axis part|, trace part)``: no loss of accuracy near 0 and pi, as ``arccos`` has.
    """
    M = np.swapaxes(np.asarray(R_a, dtype=float), -1, -2) @ R_b
    x, y, z = M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]
    s = 0.5 * np.sqrt(x * x + y * y + z * z)
    c = 0.5 * (M[..., 0, 0] + M[..., 1, 1] + M[..., 2, 2] - 1.0)
    return np.arctan2(s, c)


def axis_angle_matrices(axis: ArrayLike, angles: ArrayLike) -> NDArray[np.float64]:
    """Rotations about the unit ``axis`` ``(3,)`` by ``angles`` ``(N,)`` [rad], ``(N, 3, 3)`` (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    t = np.asarray(angles, dtype=float)
    s, c = np.sin(t)[:, None, None], np.cos(t)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def pose_distance(T1: Any, T2: Any) -> tuple[Any, Any]:
    """``(position_distance, orientation_distance)`` between two poses."""
    return position_distance(T1, T2), orientation_distance(T1, T2)


def _pair(T1: Any, T2: Any) -> tuple[NDArray, NDArray]:
    out = []
    for T in (T1, T2):
        if hasattr(T, "homogeneous"):
            T = T.homogeneous
        a = np.asarray(T, dtype=float)
        if a.shape[-2:] != (4, 4):
            raise InputError(f"pose must be 4x4 or (N, 4, 4), got shape {a.shape}")
        out.append(a)
    return out[0], out[1]
