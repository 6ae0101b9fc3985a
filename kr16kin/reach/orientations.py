"""Tool orientations to sample at each voxel of a capability map: all of SO(3), or a cone.

Both samplers are deterministic (no seed: the same ``n`` gives the same rotations on every
machine) and low-discrepancy, so that a map's index converges like ``1/n`` rather than
``1/sqrt(n)`` of random sampling, and two maps with the same ``n`` are comparable.

* :func:`uniform`: ``n`` rotations evenly spread over SO(3) by the super-Fibonacci spiral of
  M. Alexa, "Super-Fibonacci Spirals: Fast, Low-Discrepancy Sampling of SO(3)", CVPR 2022
  (Algorithm 1): unit quaternions ``(r sin a, r cos a, R sin b, R cos b)`` with
  ``s = i + 1/2``, ``r = sqrt(s/n)``, ``R = sqrt(1 - s/n)``, ``a = 2 pi s / sqrt(2)``,
  ``b = 2 pi s / psi`` (``psi^4 = psi + 4``). Their density is Haar's.
* :func:`cone`: the tool's approach axis (its z axis, the third column of the rotation:
  the axis out of the flange for the ``tool0`` frame of ROS-Industrial URDFs, as for the
  bundled KR 16-2) within ``half_angle`` of ``axis`` (default straight down, ``-z`` of the
  base frame: "tool pointing down"), with every rotation about that approach axis. The
  direction is uniform by area on the spherical cap and the spin uniform on the circle,
  both driven by Roberts' three-dimensional golden-ratio sequence
  (``u_i = frac(1/2 + i (g^-1, g^-2, g^-3))``, ``g^4 = g + 1``): the Haar measure restricted
  to the set of rotations whose approach axis lies in the cone. ``half_angle = pi`` is the
  whole of SO(3) again.

Rotations are ``(n, 3, 3)`` arrays of proper rotation matrices, in the robot's base frame.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = ["uniform", "cone", "DOWN"]

#: Straight down in the base frame: the approach axis of "tool pointing down" maps.
DOWN = (0.0, 0.0, -1.0)

_PSI = 1.533751168755204288118041  # the real root of psi^4 = psi + 4 (Alexa 2022)
_G3 = 1.220744084605759475361686  # the real root of g^4 = g + 1 (Roberts' 3-D golden ratio)


def _count(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"the number of orientations must be a positive integer, got {n!r}")
    return int(n)


def _quat_to_matrix(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(n, 4)`` unit quaternions ``(x, y, z, w)`` -> ``(n, 3, 3)`` rotation matrices."""
    x, y, z, w = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], 1)


def uniform(n: int) -> NDArray[np.float64]:
    """``n`` rotations spread uniformly over SO(3) (super-Fibonacci spiral), ``(n, 3, 3)``.

    Raises:
        InputError: ``n`` is not a positive integer.
    """
    n = _count(n)
    s = np.arange(n) + 0.5
    r, R = np.sqrt(s / n), np.sqrt(1.0 - s / n)
    a, b = 2 * np.pi * s / math.sqrt(2.0), 2 * np.pi * s / _PSI
    return _quat_to_matrix(np.stack([r * np.sin(a), r * np.cos(a), R * np.sin(b), R * np.cos(b)], -1))


def _frame_about(axis: NDArray[np.float64]) -> NDArray[np.float64]:
    """A rotation whose third column is the unit vector ``axis``."""
    t = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = t - axis * (axis @ t)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(axis, x), axis])


def cone(n: int, *, axis: ArrayLike = DOWN, half_angle: float = math.radians(30.0)) -> NDArray[np.float64]:
    """``n`` rotations whose approach (z) axis lies within ``half_angle`` [rad] of ``axis``, ``(n, 3, 3)``.

    Args:
        n: how many.
        axis: the cone's axis in the base frame (normalised here); default straight down.
        half_angle: in ``[0, pi]`` [rad]; 0 gives ``n`` spins about ``axis`` exactly.

    Raises:
        InputError: ``n`` is not a positive integer, ``axis`` is not a non-zero 3-vector or
            ``half_angle`` lies outside ``[0, pi]``.
    """
    n = _count(n)
    a = np.asarray(axis, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-12:
        raise InputError(f"axis must be a non-zero finite 3-vector, got {axis!r}")
    if not (0.0 <= float(half_angle) <= math.pi):
        raise InputError(f"half_angle must lie in [0, pi] rad, got {half_angle!r}")
    a = a / np.linalg.norm(a)
    i = np.arange(n)[:, None]
    u = np.mod(0.5 + i * np.array([_G3**-1, _G3**-2, _G3**-3]), 1.0)
    cos_t = 1.0 - (1.0 - math.cos(half_angle)) * u[:, 0]  # area-uniform on the cap
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t * cos_t))
    phi, spin = 2 * np.pi * u[:, 1], 2 * np.pi * u[:, 2]
    # approach direction in the cone's own frame (its z = axis), then a spin about it
    z = np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], -1)
    x0 = np.stack([cos_t * np.cos(phi), cos_t * np.sin(phi), -sin_t], -1)  # d z / d theta: unit, normal to z
    y0 = np.cross(z, x0)
    c, s = np.cos(spin)[:, None], np.sin(spin)[:, None]
    x, y = c * x0 + s * y0, c * y0 - s * x0
    local = np.stack([x, y, z], -1)  # columns x, y, z
    return np.einsum("ij,njk->nik", _frame_about(a), local)
