"""The robot's cell: obstacles (boxes, spheres, cylinders, meshes) and the robot's mount.

A :class:`Scene` holds solid obstacles, each with a pose in the *cell* frame, and the pose
of the robot's base frame in that cell (``mount``, KUKA's ``$ROBROOT`` in ``$WORLD``).
Collision queries (:mod:`kr16kin.cell.collision`) map the obstacles into the robot's base frame,
``T_base_obstacle = inv(mount) @ pose``, where every kr16kin pose lives.

Shapes follow coal's (and URDF's) conventions, centred on their pose's origin: a
:class:`Box` of full edge lengths ``size``; a :class:`Cylinder` along its own z axis,
``length`` long; a :class:`Sphere`; a :class:`Mesh` from a file coal can read (STL, OBJ,
DAE, ... through assimp), its vertices multiplied by ``scale`` to give metres. A mesh is a
triangle surface: a link entirely inside a closed mesh touches no triangle and is not
reported; ``convex=True`` uses the mesh's convex hull, a solid, instead.

Units: SI (metres, radians) in Python. :meth:`Scene.load` reads a TOML cell file that
declares its own units (mm and deg, or m and rad): :mod:`kr16kin.cell.cellfile`.

Magnitudes: every size, radius, length and mesh scale is a finite positive real number (not a
string, not a bool) of at most :data:`MAX_EXTENT` = 1000 m, and every position (obstacle poses,
the mount) at most :data:`MAX_EXTENT` from the cell's origin on each axis: a robot cell is metres
across, and beyond that the collision library's distances lose all precision (a 1e150 m box gave
a distance of -1.8e308 where the contact test found none).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar, Iterator, Union

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError, check_flag, short_repr
from ..poses import as_pose

__all__ = ["Box", "Sphere", "Cylinder", "Mesh", "Obstacle", "Scene", "MAX_EXTENT"]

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
        import coal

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
        import coal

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
        import coal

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
        from ..chain.meshes import load

        m = load(self.path, self.scale, what=f"mesh of obstacle {self.name!r}")
        return m.hull if self.convex else m.bvh

    def _params(self) -> dict[str, Any]:
        return {"path": str(self.path), "scale": self.scale, "convex": self.convex}


Obstacle = Union[Box, Sphere, Cylinder, Mesh]


@dataclass(frozen=True, eq=False)
class Scene:
    """Obstacles in a cell and the robot's mount pose in it.

    Attributes:
        objects: the obstacles (names unique; an unnamed one is called ``box_1``, ``sphere_2``...,
            its kind and place, or ``box_1_2`` when an obstacle named ``box_1`` is already there).
        mount: 4x4 pose of the robot's base frame in the cell frame (default identity).
        name: a label for summaries.

    Raises:
        InputError: an object that is not an obstacle, a repeated name, a bad mount pose (or one
            farther than :data:`MAX_EXTENT`).
    """

    objects: tuple[Obstacle, ...] = ()
    mount: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    name: str = "cell"

    def __post_init__(self) -> None:
        if not isinstance(self.objects, (list, tuple)):
            raise InputError(f"a scene's objects must be a tuple or list of obstacles, got {short_repr(self.objects)}")
        if not isinstance(self.name, str):
            raise InputError(f"a scene's name must be a string, got {short_repr(self.name)}")
        objs = list(self.objects)
        for i, o in enumerate(objs):
            if not isinstance(o, _Shape):
                raise InputError(f"scene object {i} must be a Box, Sphere, Cylinder or Mesh, got {type(o).__name__}")
        counts: dict[str, int] = {}
        for o in objs:
            if o.name:
                counts[o.name] = counts.get(o.name, 0) + 1
        dup = sorted(n for n, c in counts.items() if c > 1)
        if dup:
            raise InputError(f"obstacle names must be unique in a scene; repeated: {', '.join(map(repr, dup))}")
        taken = set(counts)
        for i, o in enumerate(objs):
            if not o.name:  # box_3; box_3_2 if a named obstacle is already called box_3
                auto, k = f"{o.kind}_{i + 1}", 1
                while auto in taken:
                    k += 1
                    auto = f"{o.kind}_{i + 1}_{k}"
                taken.add(auto)
                objs[i] = replace(o, name=auto)
        object.__setattr__(self, "objects", tuple(objs))
        object.__setattr__(self, "mount", _pose_or_identity(self.mount, "mount"))

    def __len__(self) -> int:
        return len(self.objects)

    def __iter__(self) -> Iterator[Obstacle]:
        return iter(self.objects)

    def __getitem__(self, name: str) -> Obstacle:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(f"no obstacle {name!r} in the scene (obstacles: {', '.join(self.names) or 'none'})")

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, Scene) and self.name == other.name and np.array_equal(self.mount, other.mount)
                and self.objects == other.objects)

    __hash__ = None  # type: ignore[assignment]

    @property
    def names(self) -> list[str]:
        return [o.name for o in self.objects]

    def poses_in_base(self) -> NDArray[np.float64]:
        """``(M, 4, 4)``: each obstacle's pose in the robot's base frame, ``inv(mount) @ pose``."""
        inv = np.linalg.inv(self.mount)
        return np.array([inv @ o.pose for o in self.objects]).reshape(-1, 4, 4)

    def with_objects(self, *objects: Obstacle) -> Scene:
        """This scene with more obstacles."""
        return replace(self, objects=self.objects + tuple(objects))

    # ------------------------------------------------------------------ TOML (kr16kin.cell.cellfile)

    @classmethod
    def load(cls, path: str | Path) -> Scene:
        """Read a TOML cell file (format: :mod:`kr16kin.cell.cellfile`, the module docstring).

        Raises:
            SceneError: the file cannot be read or parsed, lacks the unit declaration, or
                holds an unknown obstacle type, a missing or bad field (named in the message).
        """
        from .cellfile import load

        return load(path)

    @classmethod
    def loads(cls, text: str, *, base_dir: str | Path = ".", source: str = "<string>") -> Scene:
        """Parse TOML text; mesh paths are relative to ``base_dir``. See :meth:`load`."""
        from .cellfile import loads

        return loads(text, base_dir=base_dir, source=source)

    def to_toml(self, *, length: str = "mm", angle: str = "deg") -> str:
        """The scene as a TOML cell file in the given units (meshes keep their paths, made absolute)."""
        from .cellfile import dumps

        return dumps(self, length=length, angle=angle)

    def save(self, path: str | Path, **units: str) -> Path:
        """Write :meth:`to_toml` to ``path``; return it."""
        p = Path(path)
        p.write_text(self.to_toml(**units))
        return p
