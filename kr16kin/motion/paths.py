"""Cartesian paths of the tool centre point: line, circular arc, polyline; accuracy points.

The paper (Section 7) defines 21 *accuracy points* on a linear and on a curved
end-effector path and solves IK at each of them. Here a path is a curve ``p(s)`` with an
orientation ``R(s)``, parametrised by normalised arc length ``s`` in [0, 1]:

* :class:`Line` from one pose to another;
* :class:`Arc`, a circular arc given by three points (:meth:`Arc.through`) or by centre,
  axis, start point and swept angle;
* :class:`Polyline` through several points (straight segments, arc-length parametrised);
* :class:`PosePolyline` through several poses, each vertex with its own rotation (a path
  file's rows, :mod:`kr16kin.motion.pathfile`).

Orientation is either held constant (the first pose's rotation, ``orientation="constant"``)
or slerped from the first to the last rotation (``"slerp"``, uniform in ``s``).
:meth:`CartesianPath.accuracy_points` gives ``n`` poses equally spaced in arc length;
:meth:`CartesianPath.closest` gives the nearest point of the path to given positions (what the
verification measures deviation against). SI units: metres, radians.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation, Slerp

from ..errors import InputError
from ..poses import as_pose, as_poses

__all__ = ["CartesianPath", "Line", "Arc", "Polyline", "PosePolyline", "Orientation", "MIN_LENGTH"]

Orientation = Literal["constant", "slerp"]

#: Paths shorter than this [m] are rejected as zero-length.
MIN_LENGTH = 1e-9


def _vec3(x: ArrayLike, what: str) -> NDArray[np.float64]:
    a = np.asarray(x, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InputError(f"{what} must be a finite 3-vector [m], got {np.array2string(np.asarray(x))}")
    return a


def _rotation(R: Any, what: str) -> NDArray[np.float64]:
    """A 3x3 rotation from a 3x3 matrix or a 4x4 pose."""
    a = np.asarray(R.homogeneous if hasattr(R, "homogeneous") else R, dtype=float)
    if a.shape == (3, 3):
        T = np.eye(4)
        T[:3, :3] = a
        a = T
    return as_pose(a, what)[:3, :3]


class CartesianPath(ABC):
    """A TCP path ``s in [0, 1] -> pose``, ``s`` being the normalised arc length.

    Attributes:
        orientation: ``"constant"`` (rotation ``R0`` all along) or ``"slerp"`` (``R0`` -> ``R1``).
        R0, R1: the start and end rotations, ``(3, 3)``.
    """

    orientation: Orientation
    R0: NDArray[np.float64]
    R1: NDArray[np.float64]

    def _init_orientation(self, R0: Any, R1: Any, orientation: str) -> None:
        if orientation not in ("constant", "slerp"):
            raise InputError(f"orientation must be 'constant' or 'slerp', got {orientation!r}")
        self.orientation = orientation  # type: ignore[assignment]
        self.R0 = _rotation(R0, "start rotation")
        self.R1 = self.R0 if R1 is None else _rotation(R1, "end rotation")
        self._slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([self.R0, self.R1])))

    @property
    @abstractmethod
    def length(self) -> float:
        """Arc length [m]."""

    @abstractmethod
    def positions(self, s: ArrayLike) -> NDArray[np.float64]:
        """Positions [m] at parameters ``s`` (``(N,)`` in [0, 1]) -> ``(N, 3)``."""

    @abstractmethod
    def _closest_s(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """Parameter of the nearest path point to each of ``p`` ``(N, 3)``."""

    def rotations(self, s: ArrayLike) -> NDArray[np.float64]:
        """Rotations at ``s`` -> ``(N, 3, 3)``."""
        s = self._check_s(s)
        if self.orientation == "constant":
            return np.broadcast_to(self.R0, (len(s), 3, 3)).copy()
        return self._slerp(s).as_matrix()

    def poses(self, s: ArrayLike) -> NDArray[np.float64]:
        """Poses at ``s`` -> ``(N, 4, 4)``."""
        s = self._check_s(s)
        T = np.broadcast_to(np.eye(4), (len(s), 4, 4)).copy()
        T[:, :3, :3] = self.rotations(s)
        T[:, :3, 3] = self.positions(s)
        return T

    def accuracy_params(self, n: int = 21) -> NDArray[np.float64]:
        """The ``n`` parameters ``s_k = k / (n - 1)`` of the accuracy points.

        Raises:
            InputError: ``n`` is not an integer >= 2.
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise InputError(f"the number of accuracy points must be an integer >= 2, got {n!r}")
        return np.linspace(0.0, 1.0, int(n))

    def accuracy_points(self, n: int = 21) -> NDArray[np.float64]:
        """``n`` poses equally spaced in arc length, first and last at the ends -> ``(n, 4, 4)``.

        Raises:
            InputError: ``n`` is not an integer >= 2.
        """
        return self.poses(self.accuracy_params(n))

    def closest(self, p: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Nearest path points to positions ``p`` ``(N, 3)``: their parameters ``s`` and distances [m]."""
        p = np.atleast_2d(np.asarray(p, dtype=float))
        if p.ndim != 2 or p.shape[1] != 3:
            raise InputError(f"positions must have shape (N, 3), got {p.shape}")
        s = np.clip(self._closest_s(p), 0.0, 1.0)
        return s, np.linalg.norm(self.positions(s) - p, axis=1)

    @staticmethod
    def _check_s(s: ArrayLike) -> NDArray[np.float64]:
        a = np.atleast_1d(np.asarray(s, dtype=float))
        if a.ndim != 1 or not np.all(np.isfinite(a)) or np.any((a < -1e-12) | (a > 1 + 1e-12)):
            raise InputError(f"path parameters s must be finite and in [0, 1], got {np.array2string(a, threshold=6)}")
        return np.clip(a, 0.0, 1.0)


class Line(CartesianPath):
    """The straight segment between the positions of two poses.

    Args:
        start, end: 4x4 poses (or positions ``(3,)`` with ``rotation`` given).
        orientation: ``"constant"`` (the start rotation) or ``"slerp"`` (start -> end rotation).
        rotation: the rotation when ``start``/``end`` are positions.

    Raises:
        InputError: malformed poses, or start and end closer than :data:`MIN_LENGTH`.
    """

    def __init__(self, start: Any, end: Any, orientation: Orientation = "constant", rotation: Any = None) -> None:
        (p0, R0), (p1, R1) = _point_pose(start, rotation, "start"), _point_pose(end, rotation, "end")
        self.p0, self.p1 = p0, p1
        self._d = p1 - p0
        self._L = float(np.linalg.norm(self._d))
        if self._L < MIN_LENGTH:
            raise InputError(f"zero-length line: start {p0} and end {p1} coincide (length {self._L:.3g} m)")
        self._init_orientation(R0, R1, orientation)

    @property
    def length(self) -> float:
        return self._L

    def positions(self, s: ArrayLike) -> NDArray[np.float64]:
        s = self._check_s(s)
        return self.p0 + s[:, None] * self._d

    def _closest_s(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        return (p - self.p0) @ self._d / self._L**2


class Arc(CartesianPath):
    """A circular arc: ``centre + R_axis(s * angle) (start - centre)``.

    Args:
        centre: centre of the circle [m].
        axis: rotation axis (normalised here); the arc turns positively about it.
        start: first point [m] (its distance to the axis is the radius).
        angle: swept angle [rad], non-zero, ``|angle| <= 2 pi``.
        rotation: start rotation (3x3 or 4x4); ``end_rotation`` for ``"slerp"``.
        orientation: ``"constant"`` or ``"slerp"``.

    Raises:
        InputError: zero radius or angle, a zero axis, or malformed vectors.
    """

    def __init__(self, centre: ArrayLike, axis: ArrayLike, start: ArrayLike, angle: float, rotation: Any = None,
                 orientation: Orientation = "constant", end_rotation: Any = None) -> None:
        c, a, p0 = _vec3(centre, "centre"), _vec3(axis, "axis"), _vec3(start, "start")
        na = np.linalg.norm(a)
        if na < 1e-12:
            raise InputError(f"arc axis must be non-zero, got {a}")
        a = a / na
        r0 = p0 - c
        c = c + a * (a @ r0)  # centre moved into the plane of the start point
        r0 = p0 - c
        self.radius = float(np.linalg.norm(r0))
        self.angle = float(angle)
        if not np.isfinite(self.angle) or abs(self.angle) > 2 * np.pi + 1e-12:
            raise InputError(f"arc angle must be finite and |angle| <= 2 pi, got {angle!r}")
        if self.radius * abs(self.angle) < MIN_LENGTH:
            raise InputError(f"zero-length arc: radius {self.radius:.3g} m, angle {self.angle:.3g} rad")
        self.centre, self.axis = c, a
        self._u = r0 / self.radius
        self._v = np.cross(a, self._u)
        self._init_orientation(np.eye(3) if rotation is None else rotation, end_rotation, orientation)

    @classmethod
    def through(cls, p0: ArrayLike, p1: ArrayLike, p2: ArrayLike, rotation: Any = None,
                orientation: Orientation = "constant", end_rotation: Any = None) -> Arc:
        """The arc from ``p0`` through ``p1`` to ``p2``.

        Raises:
            InputError: the three points are (nearly) collinear or coincide.
        """
        a, b, c = _vec3(p0, "p0"), _vec3(p1, "p1"), _vec3(p2, "p2")
        u, v = b - a, c - a
        n = np.cross(u, v)
        nn = float(n @ n)
        scale = max(float(u @ u), float(v @ v), 1e-300)
        if nn < 1e-18 * scale**2 or scale < MIN_LENGTH**2:
            raise InputError(f"arc points {a}, {b}, {c} are collinear or coincide: no unique circle")
        centre = a + (np.cross(n, u) * (v @ v) + np.cross(v, n) * (u @ u)) / (2 * nn)
        axis = n / np.sqrt(nn)
        ang = lambda p: np.arctan2(axis @ np.cross(a - centre, p - centre), (a - centre) @ (p - centre))  # noqa: E731
        t1, t2 = np.mod(ang(b), 2 * np.pi), np.mod(ang(c), 2 * np.pi)
        if t2 < t1:  # cannot happen with the right-handed axis above, kept for safety
            axis, t2 = -axis, 2 * np.pi - t2
        return cls(centre, axis, a, float(t2), rotation=rotation, orientation=orientation, end_rotation=end_rotation)

    @property
    def length(self) -> float:
        return self.radius * abs(self.angle)

    def positions(self, s: ArrayLike) -> NDArray[np.float64]:
        th = self._check_s(s) * self.angle
        return self.centre + self.radius * (np.cos(th)[:, None] * self._u + np.sin(th)[:, None] * self._v)

    def _closest_s(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        d = p - self.centre
        th = np.arctan2(d @ self._v, d @ self._u) * np.sign(self.angle)
        th = np.mod(th, 2 * np.pi)
        amax = abs(self.angle)
        s = th / amax
        # beyond the end: nearer to whichever end point is closer in angle
        over = th > amax
        s[over] = np.where(th[over] - amax < 2 * np.pi - th[over], 1.0, 0.0)
        return s


class Polyline(CartesianPath):
    """Straight segments through ``points`` ``(K, 3)``, parametrised by arc length.

    Raises:
        InputError: fewer than 2 points, or zero total length.
    """

    def __init__(self, points: ArrayLike, rotation: Any = None, orientation: Orientation = "constant",
                 end_rotation: Any = None) -> None:
        P = np.asarray(points, dtype=float)
        if P.ndim != 2 or P.shape[1] != 3 or len(P) < 2 or not np.all(np.isfinite(P)):
            raise InputError(f"polyline points must be a finite (K >= 2, 3) array, got shape {P.shape}")
        seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
        keep = np.concatenate([[True], seg > MIN_LENGTH])
        P = P[keep]
        seg = seg[seg > MIN_LENGTH]
        if len(P) < 2:
            raise InputError(f"zero-length polyline: all {len(keep)} points coincide")
        self.points = P
        self._cum = np.concatenate([[0.0], np.cumsum(seg)]) / seg.sum()
        self._L = float(seg.sum())
        self._init_orientation(np.eye(3) if rotation is None else rotation, end_rotation, orientation)

    @property
    def length(self) -> float:
        return self._L

    def positions(self, s: ArrayLike) -> NDArray[np.float64]:
        s = self._check_s(s)
        return np.stack([np.interp(s, self._cum, self.points[:, k]) for k in range(3)], axis=1)

    def _closest_s(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        a, b = self.points[:-1], self.points[1:]
        d = b - a
        t = np.clip(np.einsum("nkj,kj->nk", p[:, None] - a, d) / np.einsum("kj,kj->k", d, d), 0, 1)
        dist = np.linalg.norm(a + t[..., None] * d - p[:, None], axis=2)
        k = np.argmin(dist, axis=1)
        i = np.arange(len(p))
        return self._cum[k] + t[i, k] * (self._cum[k + 1] - self._cum[k])



class PosePolyline(Polyline):
    """Straight segments through the positions of ``poses`` ``(K, 4, 4)``, each vertex with its own rotation.

    Between two vertices the rotation turns from the first's to the second's by slerp, uniform
    in arc length along the segment (``orientation == "vertices"``).

    Raises:
        InputError: fewer than 2 poses, malformed poses, or two consecutive poses at the same
            position (a turn on the spot is not a path of the TCP).
    """

    def __init__(self, poses: Any) -> None:
        T = as_poses(poses, "polyline poses")
        P = T[:, :3, 3]
        if len(T) < 2:
            raise InputError(f"a pose polyline needs at least 2 poses, got {len(T)}")
        seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
        same = np.flatnonzero(seg <= MIN_LENGTH)
        if len(same):
            k = int(same[0])
            raise InputError(f"poses {k} and {k + 1} are at the same position {P[k]} m: a path moves the TCP "
                             "(merge them, or drop one)")
        super().__init__(P, rotation=T[0])
        self.orientation = "vertices"  # type: ignore[assignment]
        self.vertex_rotations = T[:, :3, :3].copy()
        self.R1 = self.vertex_rotations[-1]
        self._vertex_slerp = Slerp(self._cum, Rotation.from_matrix(self.vertex_rotations))

    def rotations(self, s: ArrayLike) -> NDArray[np.float64]:
        return self._vertex_slerp(self._check_s(s)).as_matrix()


def _point_pose(x: Any, rotation: Any, what: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    a = np.asarray(x.homogeneous if hasattr(x, "homogeneous") else x, dtype=float)
    if a.shape == (3,):
        return _vec3(a, what), (np.eye(3) if rotation is None else _rotation(rotation, "rotation"))
    T = as_pose(a, what)
    return T[:3, 3].copy(), T[:3, :3].copy()
