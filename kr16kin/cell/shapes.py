"""The obstacles of a cell: boxes, spheres, cylinders and meshes, each with a pose in the cell frame.

Shapes follow coal's (and URDF's) conventions, centred on their pose's origin: a
:class:`Box` of full edge lengths ``size``; a :class:`Cylinder` along its own z axis,
``length`` long; a :class:`Sphere`; a :class:`Mesh` from a file coal can read (STL, OBJ,
DAE, ... through assimp), its vertices multiplied by ``scale`` to give metres. A mesh is a
triangle surface: a link entirely inside a closed mesh touches no triangle and is not
reported; ``convex=True`` uses the mesh's convex hull, a solid, instead.

Magnitudes: every size, radius, length and mesh scale is a finite positive real number (not a
string, not a bool) of at most :data:`MAX_EXTENT` = 1000 m, and every position (obstacle poses,
the mount of :class:`kr16kin.cell.scene.Scene`) at most :data:`MAX_EXTENT` from the cell's origin
on each axis: a robot cell is metres across, and beyond that the collision library's distances
lose all precision (a 1e150 m box gave a distance of -1.8e308 where the contact test found none).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar, Union

import coal
import numpy as np
from numpy.typing import NDArray

from ..chain.meshes import load as load_mesh
from ..errors import InputError, check_flag, short_repr
from ..poses import as_pose

__all__ = ["Box", "Sphere", "Cylinder", "Mesh", "Obstacle", "MAX_EXTENT"]


#: The largest size, radius, length, mesh scale and |coordinate| of a position in a scene [m].
MAX_EXTENT = 1000.0


def _positive(what: str, v: Any, unit: str = " [m]", limit: float = MAX_EXTENT) -> float:
    """``v`` as a float if it is a real number (not text, not a bool) in ``(0, limit]``."""
    ok = isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
    try:
        x = float(v) if ok else math.nan
    except OverflowError:  # an int of 400 digits
        x = math.inf
    if not (math.isfinite(x) and 0 < x <= limit):
        raise InputError(f"{what} must be a number in (0, {limit:g}]{unit}, got {short_repr(v)}")
    return x


def _numbers(what: str, v: Any, n: int, shape: str) -> tuple[Any, ...]:
    """``v`` as a tuple of ``n`` entries if it is a flat sequence (list, tuple, 1-D array) of them."""
    if isinstance(v, np.ndarray):
        v = list(v) if v.ndim == 1 else None
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise InputError(f"{what} must be {shape}, got {short_repr(v)}")
    return tuple(v)


def _pose_or_identity(pose: Any, what: str) -> NDArray[np.float64]:
    T = np.eye(4) if pose is None else as_pose(pose, what)
    far = np.abs(T[:3, 3]) > MAX_EXTENT
    if far.any():
        axis = "xyz"[int(np.argmax(far))]
        raise InputError(f"{what}: position {axis} = {T['xyz'.index(axis), 3]:g} m is farther than "
                         f"{MAX_EXTENT:g} m from the cell's origin")
    return T


@dataclass(frozen=True, eq=False)
class _Shape:
    kind: ClassVar[str] = ""

    def _init(self, pose: Any, name: Any) -> None:
        if not isinstance(name, str):
            raise InputError(f"an obstacle's name must be a string, got {short_repr(name)}")
        object.__setattr__(self, "pose", _pose_or_identity(pose, f"pose of {self.kind} {name!r}"))

    def geometry(self) -> Any:
        """The coal collision geometry (in the shape's own frame)."""
        raise NotImplementedError

    def moved(self, pose: Any) -> _Shape:
        """The same shape at another pose (cell frame)."""
        return replace(self, pose=as_pose(pose, f"pose of {self.kind} {self.name!r}"))

    def _params(self) -> dict[str, Any]:
        raise NotImplementedError

    def __eq__(self, other: object) -> bool:
        return (type(other) is type(self) and self.name == other.name  # type: ignore[attr-defined]
                and np.array_equal(self.pose, other.pose) and self._params() == other._params())  # type: ignore

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Box(_Shape):
    """A box of full edge lengths ``size = (x, y, z)`` [m], centred on ``pose``'s origin."""

    size: tuple[float, float, float]
    pose: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    name: str = ""
    kind: ClassVar[str] = "box"

    def __post_init__(self) -> None:
        s = _numbers(f"size of box {self.name!r}", self.size, 3, "3 edge lengths (x, y, z) [m]")
        object.__setattr__(self, "size", tuple(_positive(f"size[{i}] of box {self.name!r}", v) for i, v in enumerate(s)))
        self._init(self.pose, self.name)

    def geometry(self) -> Any:
        return coal.Box(*self.size)

    def _params(self) -> dict[str, Any]:
        return {"size": self.size}


@dataclass(frozen=True, eq=False)
class Sphere(_Shape):
    """A sphere of ``radius`` [m] centred on ``pose``'s origin."""

    radius: float
    pose: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    name: str = ""
    kind: ClassVar[str] = "sphere"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive(f"radius of sphere {self.name!r}", self.radius))
        self._init(self.pose, self.name)

    def geometry(self) -> Any:
        return coal.Sphere(self.radius)

    def _params(self) -> dict[str, Any]:
        return {"radius": self.radius}


@dataclass(frozen=True, eq=False)
class Cylinder(_Shape):
    """A solid cylinder of ``radius`` and ``length`` [m] along ``pose``'s z axis, centred on its origin."""

    radius: float
    length: float
    pose: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    name: str = ""
    kind: ClassVar[str] = "cylinder"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive(f"radius of cylinder {self.name!r}", self.radius))
        object.__setattr__(self, "length", _positive(f"length of cylinder {self.name!r}", self.length))
        self._init(self.pose, self.name)

    def geometry(self) -> Any:
        return coal.Cylinder(self.radius, self.length)

    def _params(self) -> dict[str, Any]:
        return {"radius": self.radius, "length": self.length}


@dataclass(frozen=True, eq=False)
class Mesh(_Shape):
    """A triangle mesh read from ``path``; vertices times ``scale`` (one number or three) are metres.

    ``convex=True``: its convex hull (a solid) instead of the triangle surface.
    """

    path: str | Path
    pose: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    scale: float | tuple[float, float, float] = 1.0
    name: str = ""
    convex: bool = False
    kind: ClassVar[str] = "mesh"

    def __post_init__(self) -> None:
        if not isinstance(self.path, (str, os.PathLike)):
            raise InputError(f"path of mesh {self.name!r} must be a file path, got {short_repr(self.path)}")
        p = Path(self.path)
        if not p.is_file():
            raise InputError(f"mesh file of obstacle {self.name!r} not found: {p}")
        object.__setattr__(self, "path", p)
        scale = self.scale
        s = (scale,) * 3 if isinstance(scale, (int, float, np.integer, np.floating)) else _numbers(
            f"scale of mesh {self.name!r}", scale, 3, "a number or 3 numbers")
        object.__setattr__(self, "scale", tuple(_positive(f"scale[{i}] of mesh {self.name!r}", v, "")
                                                for i, v in enumerate(s)))
        object.__setattr__(self, "convex", check_flag(self.convex, f"convex of mesh {self.name!r}"))
        self._init(self.pose, self.name)

    def geometry(self) -> Any:
        """The mesh loaded and validated by :func:`kr16kin.chain.meshes.load`: its convex hull
        (``convex=True``) or its triangle surface.

        Raises:
            InputError: the file is not a valid mesh (named, with the reason).
        """
        m = load_mesh(self.path, self.scale, what=f"mesh of obstacle {self.name!r}")
        return m.hull if self.convex else m.bvh

    def _params(self) -> dict[str, Any]:
        return {"path": str(self.path), "scale": self.scale, "convex": self.convex}


Obstacle = Union[Box, Sphere, Cylinder, Mesh]
