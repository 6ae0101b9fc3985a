"""The voxel grid of a capability map, its chunks, and the bound on the arm's reach.

Frames and units: voxel centres are TCP positions [m] in the robot's base frame, on the
lattice of integer multiples of the resolution (so that maps of different resolutions
nest and the A1 axis, when it is the base z axis, runs through voxel centres).

Reach bound (:class:`ReachBound`), from the chain alone, for any 6R arm: the origin of
joint 2 turns on a circle about the A1 axis (centre ``c``, radius ``rho``), and the TCP is
never farther from it than ``L`` = the sum of the distances between consecutive joint
origins from joint 2 on, plus the last joint's origin to the TCP (each is fixed by the
chain, whatever the joint angles: triangle inequality). A TCP position farther than ``L``
from the circle is unreachable. For an OPW arm whose wrist joint origins sit at the wrist
centre (the bundled KR 16-2) this is the OPW bound ``c2 + sqrt(a2^2 + c3^2) + c4`` from the
shoulder, exactly. The grid's box is that torus' bounding box; voxels within ``L`` plus
one resolution of the circle are solved, the others are unreachable by the bound and are
not (their index is 0).

Chunks are boxes of ``chunk`` voxels a side (the last ones along an axis shorter); each is
one task and one zarr chunk of the stored map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import product
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError

if TYPE_CHECKING:
    from ..chain.model import Arm

__all__ = ["ReachBound", "Grid", "reach_bound", "make_grid"]

Block = tuple[int, int, int]


@dataclass(frozen=True)
class ReachBound:
    """TCP positions lie within ``length`` [m] of the circle (``centre``, ``axis``, ``radius``) [m]."""

    centre: NDArray[np.float64]
    axis: NDArray[np.float64]
    radius: float
    length: float

    def distance(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Distance [m] of ``(K, 3)`` base-frame points from the circle."""
        d = np.asarray(points, dtype=float) - self.centre
        h = d @ self.axis
        rho = np.linalg.norm(d - h[:, None] * self.axis, axis=1)
        return np.asarray(np.hypot(rho - self.radius, h), dtype=np.float64)

    def box(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(lower, upper)`` corners [m] of the axis-aligned box around every reachable TCP position."""
        half = self.radius * np.sqrt(np.maximum(0.0, 1.0 - self.axis**2)) + self.length
        return self.centre - half, self.centre + half


def reach_bound(robot: Arm) -> ReachBound:
    """The :class:`ReachBound` of ``robot``'s TCP (tool included), from FK at q = 0."""
    q0 = np.zeros(robot.dof)
    o = robot.joint_origins(q0)  # (6, 3) base frame
    tcp = robot.fk(q0)[:3, 3]
    axis = robot.jacobian(q0, "base")[3:, 0]
    axis = axis / np.linalg.norm(axis)
    centre = o[0] + axis * ((o[1] - o[0]) @ axis)
    radius = float(np.linalg.norm(o[1] - centre))
    length = float(np.linalg.norm(np.diff(o[1:], axis=0), axis=1).sum() + np.linalg.norm(tcp - o[-1]))
    return ReachBound(centre, axis, radius, length)


@dataclass(frozen=True)
class Grid:
    """Voxel centres ``x``, ``y``, ``z`` [m] (base frame), cut into chunks of ``chunk`` voxels a side."""

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    z: NDArray[np.float64]
    resolution: float
    chunk: int
    bound: ReachBound

    @property
    def shape(self) -> tuple[int, int, int]:
        return len(self.x), len(self.y), len(self.z)

    @property
    def n_blocks(self) -> tuple[int, int, int]:
        return tuple(-(-n // self.chunk) for n in self.shape)  # type: ignore[return-value]

    def blocks(self) -> list[Block]:
        """Every chunk's index ``(i, j, k)``, in C order."""
        return [tuple(b) for b in product(*(range(n) for n in self.n_blocks))]  # type: ignore[misc]

    def slices(self, block: Block) -> tuple[slice, slice, slice]:
        """The voxel index ranges of ``block`` along x, y, z."""
        c = self.chunk
        return tuple(slice(i * c, min((i + 1) * c, n)) for i, n in zip(block, self.shape))  # type: ignore[return-value]

    def centres(self, block: Block) -> NDArray[np.float64]:
        """``(bx * by * bz, 3)`` voxel centres of ``block``, x slowest, z fastest (C order)."""
        sx, sy, sz = self.slices(block)
        X, Y, Z = np.meshgrid(self.x[sx], self.y[sy], self.z[sz], indexing="ij")
        return np.stack([X.ravel(), Y.ravel(), Z.ravel()], -1)

    def candidates(self, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Which voxel centres are worth solving: within the bound's length plus one resolution."""
        return self.bound.distance(points) <= self.bound.length + self.resolution


def _axis_centres(lo: float, hi: float, resolution: float) -> NDArray[np.float64]:
    k0, k1 = math.floor(lo / resolution), math.ceil(hi / resolution)
    return np.arange(k0, k1 + 1, dtype=np.float64) * resolution


def make_grid(robot: Arm, resolution: float, chunk: int) -> Grid:
    """The grid of voxel centres over ``robot``'s reach (module doc).

    Raises:
        InputError: ``resolution`` is not a positive finite length, or ``chunk`` not a positive integer.
    """
    if (isinstance(resolution, bool) or not isinstance(resolution, (int, float, np.floating))
            or not (0 < float(resolution) < math.inf)):
        raise InputError(f"resolution must be a positive length [m], got {resolution!r}")
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise InputError(f"chunk must be a positive integer (voxels per chunk edge), got {chunk!r}")
    bound = reach_bound(robot)
    lo, hi = bound.box()
    r = float(resolution)
    axes = [_axis_centres(a, b, r) for a, b in zip(lo, hi)]
    n = math.prod(len(a) for a in axes)
    if n > 2**31:
        raise InputError(f"resolution {r} m gives {n} voxels (more than 2^31): choose a coarser one")
    return Grid(x=axes[0], y=axes[1], z=axes[2], resolution=r, chunk=int(chunk), bound=bound)
