"""The robot's cell: obstacles (boxes, spheres, cylinders, meshes) and the robot's mount.

A :class:`Scene` holds solid obstacles, each with a pose in the *cell* frame, and the pose
of the robot's base frame in that cell (``mount``, KUKA's ``$ROBROOT`` in ``$WORLD``).
Collision queries (:mod:`kr16kin.collision`) map the obstacles into the robot's base frame,
``T_base_obstacle = inv(mount) @ pose``, where every kr16kin pose lives.

Shapes follow coal's (and URDF's) conventions, centred on their pose's origin: a
:class:`Box` of full edge lengths ``size``; a :class:`Cylinder` along its own z axis,
``length`` long; a :class:`Sphere`; a :class:`Mesh` from a file coal can read (STL, OBJ,
DAE, ... through assimp), its vertices multiplied by ``scale`` to give metres. A mesh is a
triangle surface: a link entirely inside a closed mesh touches no triangle and is not
reported; ``convex=True`` uses the mesh's convex hull, a solid, instead.

Units: SI (metres, radians) in Python. :meth:`Scene.load` reads a TOML cell file that
declares its own units (mm and deg, or m and rad): :mod:`kr16kin.cellfile`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar, Iterator, Union

import numpy as np
from numpy.typing import NDArray

from .errors import InputError
from .poses import as_pose

__all__ = ["Box", "Sphere", "Cylinder", "Mesh", "Obstacle", "Scene"]


def _positive(what: str, v: Any) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a positive number [m], got {v!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise InputError(f"{what} must be a positive number [m], got {v!r}")
    return x


def _pose_or_identity(pose: Any, what: str) -> NDArray[np.float64]:
    return np.eye(4) if pose is None else as_pose(pose, what)


@dataclass(frozen=True, eq=False)
class _Shape:
    kind: ClassVar[str] = ""

    def _init(self, pose: Any, name: Any) -> None:
        if not isinstance(name, str):
            raise InputError(f"an obstacle's name must be a string, got {name!r}")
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
        s = np.asarray(self.size, dtype=float).ravel() if not isinstance(self.size, str) else np.zeros(0)
        if s.shape != (3,):
            raise InputError(f"size of box {self.name!r} must be 3 edge lengths (x, y, z) [m], got {self.size!r}")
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
        p = Path(self.path)
        if not p.is_file():
            raise InputError(f"mesh file of obstacle {self.name!r} not found: {p}")
        object.__setattr__(self, "path", p)
        s = np.broadcast_to(np.asarray(self.scale, dtype=float), (3,)) if np.ndim(self.scale) <= 1 else None
        if s is None or s.shape != (3,):
            raise InputError(f"scale of mesh {self.name!r} must be a number or 3 numbers, got {self.scale!r}")
        object.__setattr__(self, "scale", tuple(_positive(f"scale of mesh {self.name!r}", v) for v in s))
        self._init(self.pose, self.name)

    def geometry(self) -> Any:
        """The mesh loaded and validated by :func:`kr16kin.meshes.load`: its convex hull
        (``convex=True``) or its triangle surface.

        Raises:
            InputError: the file is not a valid mesh (named, with the reason).
        """
        from .meshes import load

        m = load(self.path, self.scale, what=f"mesh of obstacle {self.name!r}")
        return m.hull if self.convex else m.bvh

    def _params(self) -> dict[str, Any]:
        return {"path": str(self.path), "scale": self.scale, "convex": self.convex}


Obstacle = Union[Box, Sphere, Cylinder, Mesh]


@dataclass(frozen=True, eq=False)
class Scene:
    """Obstacles in a cell and the robot's mount pose in it.

    Attributes:
        objects: the obstacles (names unique; an unnamed one is called ``box_1``, ``sphere_2``...).
        mount: 4x4 pose of the robot's base frame in the cell frame (default identity).
        name: a label for summaries.

    Raises:
        InputError: an object that is not an obstacle, a repeated name, a bad mount pose.
    """

    objects: tuple[Obstacle, ...] = ()
    mount: NDArray[np.float64] = field(default=None)  # type: ignore[assignment]
    name: str = "cell"

    def __post_init__(self) -> None:
        objs = list(self.objects)
        for i, o in enumerate(objs):
            if not isinstance(o, _Shape):
                raise InputError(f"scene object {i} must be a Box, Sphere, Cylinder or Mesh, got {type(o).__name__}")
            if not o.name:
                objs[i] = replace(o, name=f"{o.kind}_{i + 1}")
        names = [o.name for o in objs]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InputError(f"obstacle names must be unique in a scene; repeated: {', '.join(map(repr, dup))}")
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

    # ------------------------------------------------------------------ TOML (kr16kin.cellfile)

    @classmethod
    def load(cls, path: str | Path) -> Scene:
        """Read a TOML cell file (format: :mod:`kr16kin.cellfile`, the module docstring).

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
